"""``coordchart study STUDY.toml --out DIR [--workers N] [--scheduler tcp://HOST:PORT]``.

Exit status: 0 the table is complete (invalid or deadlocked cases are rows,
not failures); 2 the study file is invalid; 1 the cluster cannot be reached,
a worker process died, or the outputs cannot be written; 130 interrupted.
After 1 or 130 every finished case is stored under ``DIR/cases``, and a
rerun solves only the missing ones.
"""

from __future__ import annotations

import argparse
import sys
from concurrent.futures import Executor
from concurrent.futures.process import BrokenProcessPool
from contextlib import ExitStack
from pathlib import Path

from .runner import Progress, run_study
from .spec import StudyError, load_study

EXIT_INVALID = 2
EXIT_FAILED = 1
EXIT_INTERRUPTED = 130
#: How long to wait for a Dask scheduler to answer.
SCHEDULER_TIMEOUT = "20s"
RERUN = "rerun the same command to solve only the missing cases"


def run(args: argparse.Namespace) -> int:
    """Run a study from parsed arguments (``study``, ``out``, ``workers``, ``scheduler``, ``no_figures``)."""
    try:
        study = load_study(args.study)
    except StudyError as exc:
        return _fail(EXIT_INVALID, f"invalid study: {exc}")
    if args.workers is not None and args.workers < 1:
        return _fail(EXIT_INVALID, f"--workers must be at least 1, got {args.workers}")
    total = len(study)
    try:
        with ExitStack() as stack:
            executor = _dask_executor(args.scheduler, stack) if args.scheduler else None
            result = run_study(
                study,
                args.out,
                executor=executor,
                workers=args.workers,
                progress=Progress(),
                figures=not args.no_figures,
            )
    except KeyboardInterrupt:
        return _fail(EXIT_INTERRUPTED, f"interrupted: {_stored(args.out)} of {total} cases stored; {RERUN}")
    except BrokenProcessPool:
        return _fail(EXIT_FAILED, f"a worker process died: {_stored(args.out)} of {total} cases stored; {RERUN}")
    except (ImportError, OSError) as exc:
        return _fail(EXIT_FAILED, str(exc))
    counts = ", ".join(f"{n} {status}" for status, n in sorted(result.counts().items()))
    print(
        f"{study.scenario_path.stem}: {total} cases ({counts}); solved {result.solved}, "
        f"{total - result.solved} read from {Path(args.out) / 'cases'}"
    )
    print("wrote " + ", ".join(str(p) for p in result.written))
    return 0


def _dask_executor(address: str, stack: ExitStack) -> Executor:
    """A ``concurrent.futures`` executor on a Dask cluster (closed with ``stack``)."""
    try:
        from distributed import Client
    except ImportError:
        raise ImportError("--scheduler needs Dask: pip install 'coordchart[dask]'") from None
    try:
        client = stack.enter_context(Client(address, timeout=SCHEDULER_TIMEOUT))
    except (OSError, TimeoutError) as exc:
        raise OSError(f"cannot reach the Dask scheduler at {address}: {exc}") from None
    return client.get_executor()


def _stored(out: Path) -> int:
    return len(list((Path(out) / "cases").glob("*.json")))


def _fail(code: int, message: str) -> int:
    # A progress bar (drawn on a terminal only) leaves its line open: the message starts a new one.
    print(f"{chr(10) if sys.stderr.isatty() else ''}coordchart: {message}", file=sys.stderr)
    return code
