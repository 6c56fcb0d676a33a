"""Running a study: one :func:`backhoe.simulate` call per task, on Dask or in this process.

Each task's rows are written to their own Parquet part file, ``<out>.parts/part-NNNNN.parquet``,
as soon as the task completes (by the client: the workers need no shared filesystem); a part is
written to a temporary name and renamed, so a part file that exists is complete. When every
task is done the parts are assembled, sorted by rollout, into the single file ``out`` that
pandas, Polars, DuckDB and pyarrow read directly. ``resume=True`` skips the tasks whose part
is there (and belongs to this study: its hash is in the part's metadata). A worker that dies
mid-task loses nothing: the scheduler reruns its tasks elsewhere (Dask's
``distributed.scheduler.allowed-failures``, 3 by default), and the rows of the finished tasks
are already on disk.
"""

from __future__ import annotations

import dataclasses
import json
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from backhoe.errors import BackhoeError, InputError, short_repr
from backhoe.sim.simulate import simulate
from backhoe.study.metrics import METRICS, metric_columns, record_for
from backhoe.study.spec import (
    PARAMETERS,
    Study,
    Task,
    cycle_of,
    machine_of,
    soil_of,
    study_tasks,
    value,
)

__all__ = ["StudyRun", "run_task", "run_study", "parts_folder", "SERIAL", "EXTRA"]

SERIAL = "serial"  # scheduler= this: the tasks in this process, one after the other, no Dask
EXTRA = "pip install 'backhoe[study]'"
_META = b"backhoe.study"  # key of the study's hash in every part's metadata


@dataclass(frozen=True)
class StudyRun:
    """What :func:`run_study` did.

    Attributes
    ----------
    out : Path
        The results file.
    rollouts : int
        Rows in it.
    succeeded : int
        Rows with ``success`` true (None when the study does not keep ``success``).
    tasks_run, tasks_skipped : int
        Tasks computed now, and tasks whose part ``resume`` found complete.
    seconds : float
        Wall time of the tasks (cluster start included, assembly excluded) [s].
    """

    out: Path
    rollouts: int
    succeeded: int | None
    tasks_run: int
    tasks_skipped: int
    seconds: float


def run_task(study: Study, task: Task) -> list[dict]:
    """The rows of one task: one simulate call over its rollouts.

    A task whose machine or run fails on its inputs (a design that does not assemble, a
    cycle the machine cannot reach) gives rows with ``success`` False and the error in
    ``message``; the metric columns are then missing (null in the table).

    Parameters
    ----------
    study : Study
        The study.
    task : Task
        One of :func:`backhoe.study.study_tasks`.

    Returns
    -------
    list of dict
        One row per rollout, in the task's order: ``rollout``, ``task``, the axes' columns,
        ``message`` and the metrics' columns.
    """
    rows = [{"rollout": r["rollout"], "task": task.index,
             **{c: r[c] for c in study.columns}, "message": ""} for r in task.rollouts]  # fmt: skip
    try:
        with np.errstate(all="ignore"):
            result, machine = _simulate(study, task.rollouts, seed=study.spec.seed + task.index)
        metrics = metric_columns(study.spec.metrics, result, machine)
    except BackhoeError as err:
        fail = {"success": False} if "success" in study.spec.metrics else {}
        return [row | fail | {"message": str(err)} for row in rows]
    return [row | m for row, m in zip(rows, metrics, strict=True)]


def _simulate(study: Study, rollouts, *, seed: int):
    """One batched run of rollouts that share their machine, cycle, model and noise."""
    first, spec = rollouts[0], study.spec
    machine, cycle = machine_of(study, first), cycle_of(study, first)
    B = len(rollouts)
    model = None
    error = float(value(study, first, "payload_error"))
    if error:
        model = dataclasses.replace(machine, mass=machine.mass + np.eye(machine.n)[-1] * error)
    soils = [soil_of(study, r) for r in rollouts]
    ground = {}
    if soils[0] is not None:
        ground = dict(soil=soils, terrain=spec.terrain, soil_model=spec.soil_model)
    q0 = np.broadcast_to(np.asarray(cycle.start, float), (B, machine.n))
    result = simulate(
        machine, cycle, controller=spec.controller, dt=spec.dt, integrator=spec.integrator,
        gains=_gains(study, rollouts, machine.n), model=model,
        noise=float(value(study, first, "noise")), seed=seed, q0=q0,
        tracking_tolerance=np.radians(spec.tracking_tolerance_deg), fast=spec.fast,
        record=record_for(spec.metrics) or "outcomes", threads=worker_threads(), **ground,
    )  # fmt: skip
    return result, machine


def worker_threads() -> int | None:
    """The Dask worker's own thread count when a task runs on one (its batch then runs on those
    threads, not on one per core: a LocalCluster of one worker per core would otherwise run
    cores^2 threads); None elsewhere (one per core)."""
    try:
        from distributed import get_worker
    except ImportError:
        return None
    try:
        worker = get_worker()
    except ValueError:  # not on a worker
        return None
    return int(worker.state.nthreads)


def _gains(study: Study, rollouts, n: int):
    g = study.spec.gains
    if g is not None:
        return {"kp": g.kp, "kd": g.kd}
    if "gains.kp" not in study.spec.axes:
        return None  # derived from the machine (backhoe.control.make_controller)
    col = {k: np.array([[r[f"gains.{k}"]] * n for r in rollouts], float) for k in ("kp", "kd")}
    return col


# --- running ---------------------------------------------------------------------------------


def parts_folder(out) -> Path:
    """Where the part files of the results file `out` go: ``<out>.parts``."""
    out = Path(out)
    return out.with_name(out.name + ".parts")


def _part(folder: Path, task: Task) -> Path:
    return folder / f"part-{task.index:05d}.parquet"


def _arrow():
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise BackhoeError(f"a study's results are Parquet, which needs pyarrow: {EXTRA}") from None
    return pa, pq


def _write_part(study: Study, task: Task, rows: list[dict], path: Path) -> None:
    pa, pq = _arrow()
    table = _table(rows).replace_schema_metadata({_META: study.key.encode()})
    tmp = path.with_name(path.name + f".tmp{os.getpid()}")
    pq.write_table(table, tmp)
    os.replace(tmp, path)  # atomic: a part that exists is complete


def _table(rows: list[dict]):
    pa, _ = _arrow()
    columns = list(dict.fromkeys(c for r in rows for c in r))
    return pa.table({c: [r.get(c) for r in rows] for c in columns})


def _complete(study: Study, task: Task, path: Path) -> bool:
    """The part of `task` is there, readable, of this study and holds exactly its rollouts."""
    _, pq = _arrow()
    if not path.is_file():
        return False
    try:
        meta = pq.read_schema(path).metadata or {}
        numbers = pq.read_table(path, columns=["rollout"]).column("rollout").to_pylist()
    except (OSError, ValueError):  # cut short or not Parquet: run the task again
        return False
    if meta.get(_META) != study.key.encode():
        raise InputError(
            f"`out`: {path} belongs to another study (its hash differs); remove "
            f"{path.parent} or choose another `out`"
        )
    return numbers == task.numbers


def run_study(study: Study, *, scheduler=None, workers: int | None = None, out,
              resume: bool = False, progress: bool = True) -> StudyRun:  # fmt: skip
    """Run every task of a study and write one row per rollout to the Parquet file `out`.

    Parameters
    ----------
    study : Study
        From :func:`backhoe.study.load_study`.
    scheduler : None, str or distributed.Client
        None: a ``dask.distributed.LocalCluster`` of `workers` processes (default one per
        core), one thread each, started and closed here. An address (``tcp://HOST:PORT``):
        a running Dask scheduler. A ``distributed.Client``: its cluster. ``"serial"``: the
        tasks in this process, without Dask.
    workers : int or None
        Worker processes of the local cluster (only with scheduler=None), >= 1.
    out : str or Path
        The results file (``.parquet``); the parts go to ``<out>.parts`` beside it.
    resume : bool
        Skip the tasks whose part file is complete; False runs every task again (removing the
        parts folder's old parts first).
    progress : bool
        A tqdm bar over completed tasks on stderr.

    Returns
    -------
    StudyRun
    """
    out = Path(out)
    if out.suffix.lower() != ".parquet":
        raise InputError(f"`out` {short_repr(str(out))} must end in .parquet")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                or workers < 1):  # fmt: skip
        raise InputError(f"`workers` must be an integer >= 1; got {short_repr(workers)}")
    if workers is not None and scheduler is not None:
        raise InputError("`workers` sizes the local cluster; a given scheduler has its own")
    _arrow()
    folder = parts_folder(out)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise InputError(f"`out`: cannot create {folder} ({err.strerror})") from None
    tasks = study_tasks(study)
    if not resume:
        for old in folder.glob("part-*.parquet"):
            old.unlink()
    todo = [t for t in tasks if not (resume and _complete(study, t, _part(folder, t)))]
    bar = tqdm(total=len(tasks), initial=len(tasks) - len(todo), desc="study", unit="task",
               file=sys.stderr, disable=None if progress else True, leave=False)  # fmt: skip
    t0 = time.perf_counter()
    with bar:
        for task, rows in _execute(study, todo, scheduler, workers):
            _write_part(study, task, rows, _part(folder, task))
            bar.update(1)
    seconds = time.perf_counter() - t0
    rows = _assemble(study, tasks, folder, out)
    ok = None
    if "success" in study.spec.metrics:
        ok = sum(bool(r) for r in rows.column("success").to_pylist())
    return StudyRun(out, rows.num_rows, ok, len(todo), len(tasks) - len(todo), seconds)


def _execute(study: Study, tasks: list, scheduler, workers):
    """(task, rows) as the tasks complete."""
    if scheduler == SERIAL:
        for t in tasks:
            yield t, run_task(study, t)
        return
    if not tasks:
        return
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise BackhoeError(f"running a study on Dask needs dask.distributed: {EXTRA}") from None
    cluster = None
    if scheduler is None:
        n = workers or os.cpu_count() or 1
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               dashboard_address=None)  # fmt: skip
        client = Client(cluster)
    elif isinstance(scheduler, str):
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError, ValueError) as err:
            raise InputError(f"`scheduler` {scheduler!r}: cannot connect ({err})") from None
    elif isinstance(scheduler, Client):
        client = scheduler
    else:
        raise InputError(f"`scheduler` must be None, an address, a distributed.Client or "
                         f"{SERIAL!r}; got {short_repr(scheduler)}")  # fmt: skip
    try:
        # the study goes by value in every task (it is small): a scattered copy dies with the
        # worker holding it, and the tasks that need it are then cancelled, not retried
        futures = {client.submit(run_task, study, t, key=f"study-{study.key[:12]}-{t.index}",
                                 pure=False): t for t in tasks}  # fmt: skip
        for fut in as_completed(futures):
            yield futures[fut], fut.result()
    finally:
        if client is not scheduler:
            client.close()
        if cluster is not None:
            cluster.close()


def _assemble(study: Study, tasks, folder: Path, out: Path):
    """Concatenate the parts into `out`, sorted by rollout; returns the table."""
    pa, pq = _arrow()
    tables = [pq.read_table(_part(folder, t)).replace_schema_metadata(None) for t in tasks]
    table = pa.concat_tables(tables, promote_options="default") if tables else pa.table({})
    if table.num_rows:
        table = table.sort_by("rollout")
    units = {c: PARAMETERS.get(c, ("machine file's unit",))[0] for c in study.columns}
    meta = {
        b"backhoe.study": study.key.encode(),
        b"backhoe.study.axes": json.dumps(list(study.columns)).encode(),
        b"backhoe.study.units": json.dumps(units | {m: METRICS[m].unit for m in study.spec.metrics}).encode(),
        b"backhoe.study.metrics": json.dumps(list(study.spec.metrics)).encode(),
    }  # fmt: skip
    tmp = out.with_name(out.name + f".tmp{os.getpid()}")
    try:
        pq.write_table(table.replace_schema_metadata(meta), tmp)
        os.replace(tmp, out)
    except OSError as err:
        raise InputError(
            f"`out` {short_repr(str(out))} cannot be written ({err.strerror})"
        ) from None
    return table
