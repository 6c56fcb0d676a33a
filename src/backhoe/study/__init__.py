"""Studies: many rollouts of :func:`backhoe.simulate` over parameter axes (soils, gains,
payload error, noise, machine designs, cycles), run as Dask tasks, one Parquet row per rollout.

:func:`load_study` reads a study file (docs/studies.md), :func:`study_rollouts` lists its
rollouts, :func:`run_study` runs them (a ``dask.distributed.LocalCluster`` by default, any
scheduler when given; the extra ``backhoe[study]``), :func:`main_effects` summarises a results
file. Dask and pyarrow are imported only when a study runs or is read.
"""

from backhoe.study.metrics import METRICS, StudyMetric
from backhoe.study.run import SERIAL, StudyRun, parts_folder, run_study, run_task
from backhoe.study.spec import (
    MAX_ROLLOUTS,
    PARAMETERS,
    Study,
    StudySpec,
    Task,
    load_study,
    study_from_dict,
    study_rollouts,
    study_tasks,
)
from backhoe.study.summary import AxisEffect, MainEffects, main_effects, read_results

__all__ = [
    "METRICS",
    "StudyMetric",
    "PARAMETERS",
    "MAX_ROLLOUTS",
    "SERIAL",
    "Study",
    "StudySpec",
    "Task",
    "StudyRun",
    "load_study",
    "study_from_dict",
    "study_rollouts",
    "study_tasks",
    "run_task",
    "run_study",
    "parts_folder",
    "AxisEffect",
    "MainEffects",
    "main_effects",
    "read_results",
]
