import sys

from backhoe.cli.main import main

sys.exit(main())
