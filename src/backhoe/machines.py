"""Machine files: a built-in preset by name or a TOML file by path, validated into a Machine.

Loading validates the schema (:mod:`backhoe.model.spec`), builds the :class:`~backhoe.Machine`
and checks its cylinders against its geometry (stroke-limited joint ranges,
:mod:`backhoe.hydraulics.build`), so this sits above both the model and the hydraulics.
"""

from __future__ import annotations

from pathlib import Path

from pydantic import ValidationError

from backhoe.errors import MachineFileError, validation_message
from backhoe.hydraulics.build import attach_hydraulics
from backhoe.model.files import names_in, preset_folder, read_toml
from backhoe.model.machine import Machine, machine_from_spec
from backhoe.model.spec import MachineSpec

__all__ = ["load_machine", "machine_from_dict", "preset_names"]


def machine_from_dict(data: dict, *, source: str = "<dict>") -> Machine:
    """Validate a parsed machine file (a dict as read from TOML) into a :class:`Machine`.

    Parameters
    ----------
    data : dict
        The machine's fields as read from TOML (:class:`backhoe.model.spec.MachineSpec`).
    source : str
        Where the data came from, named in error messages.

    Returns
    -------
    Machine
        With its hydraulics attached and checked when the data has a hydraulics section.
    """
    try:
        spec = MachineSpec.model_validate(data)
    except ValidationError as err:
        raise MachineFileError(validation_message(err, source)) from None
    m = machine_from_spec(spec, source)
    if spec.hydraulics is not None:
        m = attach_hydraulics(m, spec.hydraulics, source)
    return m


def preset_names() -> list[str]:
    """Names of the built-in machines."""
    return names_in(preset_folder())


def load_machine(name_or_path: str | Path) -> Machine:
    """Load a built-in machine by name (e.g. ``"mini-backhoe"``) or a machine file by path.

    Parameters
    ----------
    name_or_path : str or Path
        A name in :func:`preset_names` or a TOML machine file.

    Returns
    -------
    Machine

    Examples
    --------
    >>> m = load_machine("mini-backhoe")
    >>> m.n, m.joint_names
    (3, ('boom', 'arm', 'bucket'))
    """
    data, source = read_toml(
        name_or_path, preset_folder(), kind="machine", builtin="built-in preset", label="preset",
        error=MachineFileError,
    )  # fmt: skip
    return machine_from_dict(data, source=source)
