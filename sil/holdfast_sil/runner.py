"""Run scenarios by name, in parallel worker processes or on a Dask cluster, and save their outputs.

One runner for ``report``, ``sweep`` and ``capability``:
  * ``run_many(jobs, n_jobs)``: a fixed list of (scenario, overrides) jobs over a local process pool (default), or,
    with ``scheduler=``, over Dask (``"local"``: a LocalCluster of this machine's cores; else a scheduler address);
  * ``Executor``: submit / wait-for-any over the same backends, for work whose next job depends on a result (the
    capability analysis' bisection). ``InlineExecutor`` runs each job at once in this process (the reference),
    ``DaskExecutor`` on a cluster.
A job's result depends only on the job (fixed seeds, fixed-step integration), never on where or in what order it
runs, so every backend returns the same figures.
"""

from __future__ import annotations

import hashlib
import json
import multiprocessing as mp
import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from . import metrics, sim
from .scenario import load_scenario

Job = tuple[str, dict[str, Any]]


def run_one(name: str, overrides: dict[str, Any] | None = None, variant: str = "double",
            progress: bool = False) -> sim.Result:
    scn = load_scenario(name, overrides or {})
    return sim.run(scn, variant=variant, progress=progress)


def _worker(job: tuple[str, dict[str, Any], str]) -> sim.Result:
    name, over, variant = job
    return run_one(name, over, variant)


def run_many(jobs: Sequence[Job], n_jobs: int = 0, variant: str = "double", progress: bool = True,
             desc: str = "runs", scheduler: str | None = None) -> list[sim.Result]:
    """Run (scenario, overrides) jobs, in order, over n_jobs processes (0: all cores), or on Dask when scheduler is
    given ("local" or an address, see DaskExecutor). A progress bar on stderr."""
    n_jobs = n_jobs or os.cpu_count() or 1
    full = [(n, o, variant) for n, o in jobs]
    bar = None
    if progress:
        from tqdm import tqdm  # type: ignore[import-untyped,unused-ignore]
        bar = tqdm(total=len(full), desc=desc, unit="run")
    out: list[sim.Result] = []
    if scheduler is not None:
        with DaskExecutor(scheduler, n_workers=n_jobs) as ex:
            handles = [ex.submit(_worker, j) for j in full]
            pending = set(range(len(handles)))
            done: dict[int, sim.Result] = {}
            while pending:
                for h, r in ex.wait_any([handles[i] for i in pending]):
                    i = handles.index(h)
                    done[i] = r
                    pending.discard(i)
                    if bar is not None:
                        bar.update(1)
            out = [done[i] for i in range(len(handles))]
    elif n_jobs == 1 or len(full) == 1:
        for j in full:
            out.append(_worker(j))
            if bar is not None:
                bar.update(1)
    else:
        ctx = mp.get_context("fork")
        with ctx.Pool(min(n_jobs, len(full))) as pool:
            for r in pool.imap(_worker, full):
                out.append(r)
                if bar is not None:
                    bar.update(1)
    if bar is not None:
        bar.close()
    return out


def save_run(res: sim.Result, outdir: Path) -> dict[str, Any]:
    """Write DIR/metrics.json and DIR/timeseries.npz; return the metrics."""
    outdir.mkdir(parents=True, exist_ok=True)
    m = metrics.from_result(res)
    (outdir / "metrics.json").write_text(json.dumps(m, indent=2) + "\n")
    arrays: dict[str, Any] = {"t": res.t, "eta": res.eta, "nu": res.nu, "d": res.d, "tau_hull": res.tau_hull,
                              "f_act": res.f_act, "alpha_act": res.alpha_act, "status": res.status}
    arrays.update({f"out_{k}": v for k, v in res.out.items()})
    if res.eta_wf is not None:  # first-order wave motion and what the controller was given (D-SEA)
        arrays.update(eta_wf=res.eta_wf, nu_wf=res.nu_wf)
    if res.info.get("sensors") == "realistic":
        inp = res.info["inputs"]
        arrays.update(in_eta=np.array(inp["eta"], dtype=float), in_nu=np.array(inp["nu"], dtype=float))
    np.savez_compressed(outdir / "timeseries.npz", allow_pickle=False, **arrays)
    return m


# ---------------------------------------------------------------------------------------------------------------
# Executors: submit a job, wait for any to finish. The capability analysis drives its bisection with them.

def build_fingerprint() -> dict[str, str]:
    """What a worker must share with the client for identical results: the holdfast_sil sources and the compiled
    firmware modules and the C plant (sha256 over their bytes, in name order; the plant module's absence counts,
    since a worker without it runs the Python plant: the same bits, but then a different build)."""
    pkg = Path(__file__).resolve().parent
    h_src = hashlib.sha256()
    for p in sorted(pkg.glob("*.py")):
        h_src.update(p.name.encode() + b"\0" + p.read_bytes())
    h_so = hashlib.sha256()
    for p in sorted([*pkg.glob("_hf_core_*.so"), *pkg.glob("_hf_plant*.so")]):
        h_so.update(p.name.encode() + b"\0" + p.read_bytes())
    return {"sources": h_src.hexdigest()[:16], "core_modules": h_so.hexdigest()[:16]}


class Executor:
    """submit(fn, *args) -> handle; wait_any(handles) -> [(handle, result), ...] (at least one)."""

    n_workers = 1

    def submit(self, fn: Callable[..., Any], *args: Any) -> Any:
        raise NotImplementedError

    def wait_any(self, handles: Sequence[Any]) -> list[tuple[Any, Any]]:
        raise NotImplementedError

    def close(self) -> None:
        """Release the workers (no-op for the inline executor)."""

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class _Done:
    """A finished inline job (identity is the handle)."""

    def __init__(self, result: Any) -> None:
        self.result = result


class InlineExecutor(Executor):
    """Every job runs at once, in this process: the in-process reference the distributed results must match."""

    def submit(self, fn: Callable[..., Any], *args: Any) -> Any:
        return _Done(fn(*args))

    def wait_any(self, handles: Sequence[Any]) -> list[tuple[Any, Any]]:
        return [(h, h.result) for h in handles]


class WorkerMismatch(RuntimeError):
    """A Dask worker runs another build of holdfast than the client."""


class DaskExecutor(Executor):
    """Jobs on dask.distributed.

    scheduler ``"local"`` (or None): a LocalCluster on this machine, n_workers processes (0: all cores) of one
    thread each, closed with the executor. Otherwise the address of a running scheduler (``tcp://host:8786``);
    its workers must import the same holdfast_sil with its compiled modules (docs/capability.md): this is checked
    at start (build_fingerprint on every worker) and a mismatch is refused, because it would change results.
    """

    def __init__(self, scheduler: str | None = "local", n_workers: int = 0) -> None:
        from distributed import Client, LocalCluster
        self._cluster: Any = None
        self.client: Any = None
        if scheduler in (None, "local"):
            n = n_workers or os.cpu_count() or 1
            # one thread per worker process (the sim is pure Python + a C core: threads would share one GIL);
            # BLAS single-threaded in the workers (numpy's small matrix products gain nothing from threads)
            self._cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                                         env={"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"})
            self.client = Client(self._cluster)
        else:
            self.client = Client(scheduler)
        try:
            self.client.wait_for_workers(1, timeout=60)
            mine = build_fingerprint()
            theirs = self.client.run(build_fingerprint)
            bad = {w: f for w, f in theirs.items() if f != mine}
            if bad:
                raise WorkerMismatch(f"workers {sorted(bad)} run another holdfast build ({next(iter(bad.values()))} "
                                     f"vs this client's {mine}); install the same commit and `make pybind` there")
            self.n_workers = len(theirs)
        except BaseException:
            self.close()
            raise

    def submit(self, fn: Callable[..., Any], *args: Any) -> Any:
        return self.client.submit(fn, *args, pure=False)

    def wait_any(self, handles: Sequence[Any]) -> list[tuple[Any, Any]]:
        from distributed import wait
        done, _ = wait(list(handles), return_when="FIRST_COMPLETED")
        return [(f, f.result()) for f in handles if f in done]

    def close(self) -> None:
        client = getattr(self, "client", None)
        if client is not None:
            client.close()
            self.client = None
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None
