"""The ``coordchart`` command line: ``check``, ``chart``, ``solve``, ``replay`` and ``study`` (docs/SCENARIO.md).

Exit status: 0 success; 2 invalid scenario (or option); 3 no monotone collision-free
coordination exists; 1 planning failed otherwise, the outputs cannot be written, or an internal error;
130 interrupted. Errors are one sentence on stderr, never a traceback, and no output file of a failed
run is written: every output of a run goes through one atomic commit.
"""

from __future__ import annotations

import argparse
import math
import re
import sys
import time
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager, nullcontext
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn

from ...errors import CoordChartError, NoCoordinationError, OutputError, ScenarioError
from ..model.sampling import DT_RANGE
from ..pipeline import EFFORTS
from ..report.drawing import FigureWorker, figures_of

if TYPE_CHECKING:
    from ...chart.scenario import Scenario

EXIT_INVALID = 2
EXIT_NO_COORDINATION = 3
EXIT_PLANNING = 1
EXIT_INTERRUPTED = 130
#: ``replay`` only: the replayed run collides (its trajectory.csv and summary.json are written all the same).
EXIT_COLLIDED = 4
#: What ``coordchart --help`` says first.
DESCRIPTION = (
    "Plan minimum-time, collision-free motion of two SCARA arms on their designated paths. "
    "The scenario file and every output are described in docs/SCENARIO.md."
)
#: The exit statuses, as every ``--help`` lists them.
EXIT_CODES = (
    "exit status: 0 success; 1 planning failed, the outputs cannot be written, or an internal error; "
    "2 invalid scenario or option; 3 valid, but no monotone collision-free coordination exists; "
    "4 (replay) the replayed run collides; 130 interrupted (Ctrl-C)"
)
#: Outputs ``solve`` writes only when asked; those a run does not write are removed with its commit.
OPTIONAL_OUTPUTS = (
    "chart.png",
    "joints.png",
    "joints_smooth.png",
    "animation.gif",
    "handshakes.json",
    "trajectory_smooth.csv",
)


class _Version(argparse.Action):
    """``--version``: the installed version, looked up only when asked (it costs start-up)."""

    def __init__(self, option_strings: list[str], dest: str, **kwargs: Any) -> None:
        super().__init__(option_strings, dest, nargs=0, help="show the version and exit")

    def __call__(self, parser: argparse.ArgumentParser, *args: Any) -> None:
        from ... import __version__

        print(f"coordchart {__version__}")
        parser.exit()


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one sentence and a pointer to ``--help`` rather than the whole usage."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_INVALID, f"{self.prog}: {message} (see {self.prog} --help)\n")


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="coordchart", description=DESCRIPTION, epilog=EXIT_CODES)
    parser.add_argument("--version", action=_Version)
    commands = parser.add_subparsers(dest="command", required=True)
    for name, text in (
        ("solve", "plan the minimum-time collision-free coordination"),
        ("chart", "write the coordination chart"),
        ("check", "validate a scenario without planning"),
    ):
        command = commands.add_parser(name, help=text, description=text, epilog=EXIT_CODES)
        command.add_argument(
            "scenario", nargs="?", type=Path, help="scenario TOML file (default: the built-in default scenario)"
        )
        if name != "check":
            command.add_argument("--out", type=_folder("--out"), required=True, help="output folder")
            command.add_argument("--no-figures", action="store_true", help="write no PNG figures")
        if name == "solve":
            low, high = DT_RANGE
            command.add_argument(
                "--dt",
                type=float,
                default=1e-3,
                help=f"sample step of trajectory.csv, s, from {low:g} to {high:g} (default: %(default)g)",
            )
            command.add_argument("--animate", action="store_true", help="also write animation.gif")
            command.add_argument(
                "--effort",
                choices=EFFORTS,
                default="default",
                help="max: refine the time-domain NLP's schedule once more on a finer mesh, a few seconds more where "
                "the NLP runs (default: %(default)s)",
            )
            command.add_argument(
                "--quiet", action="store_true", help="show no progress on stderr (shown only on a terminal)"
            )
            command.add_argument("--handshakes", action="store_true", help="also write handshakes.json")
            command.add_argument("--handshake-plan", action="store_true", help=HANDSHAKE_PLAN_HELP)
            command.add_argument(
                "--smooth",
                action="store_true",
                help="also write trajectory_smooth.csv, jerk-limited (the scenario's jerk_limit, or each joint's "
                "acceleration limit over 50 ms)",
            )
            command.add_argument(
                "--ros",
                type=_folder("--ros"),
                metavar="DIR",
                help="also write DIR/robot1.yaml, DIR/robot2.yaml, DIR/cell.yaml (trajectory_msgs/JointTrajectory) "
                "and the rosbag2 DIR/bag (needs the ros extra)",
            )
            command.add_argument(
                "--ros-start",
                type=_start_time,
                default=0.0,
                metavar="SECONDS",
                help="header.stamp of every ROS message: when the motion starts, s since the UNIX epoch "
                "(default: 0, start on receipt)",
            )
    _add_replay(commands)
    _add_study_parser(commands)
    return parser


#: The ``coordchart replay`` fault flags: the fields after ``robotN:`` and what they are.
FAULT_FLAGS = {"delay": ("SECONDS", "late start"), "pause": ("AT:FOR", "pause"), "slow": ("SHARE", "share of speed")}


def parse_fault(flag: str, text: str) -> tuple[int, tuple[float, ...]]:
    """One ``coordchart replay`` fault: ``--delay robot2:0.2``, ``--pause robot1:0.4:0.1``, ``--slow robot2:0.7``.

    Returns the arm (from 0) and the numbers: the late start (s); the pause's
    start time since the cycle began and its length (s); the share of speed.

    Raises
    ------
    ValueError
        One sentence naming the flag and the value.
    """
    fields, meaning = FAULT_FLAGS[flag]
    robot, *parts = text.split(":")
    try:
        numbers = tuple(float(part) for part in parts)
    except ValueError:
        numbers = ()
    valid = re.fullmatch(r"robot[1-9][0-9]*", robot) is not None and len(numbers) == fields.count(":") + 1
    valid = valid and all(math.isfinite(v) for v in numbers)
    valid = valid and (0.0 < numbers[0] <= 1.0 if flag == "slow" else min(numbers) >= 0.0)
    if not valid:
        rule = "in (0, 1]" if flag == "slow" else "seconds >= 0"
        raise ValueError(f"--{flag} must be robot1:{fields}, robot2:{fields}, ... ({meaning}, {rule}), got {text!r}")
    return int(robot[5:]) - 1, numbers


@contextmanager
def stage_line(name: str, quiet: bool = False) -> Iterator[Callable[[str], None] | None]:
    """A ``progress`` for :func:`~coordchart.schedule.pipeline.solve.solve`: the current stage on one stderr line.

    Only on a terminal and unless ``quiet``; the line is cleared when the block ends, whatever happens.
    """
    if quiet or not sys.stderr.isatty():
        yield None
        return
    started = time.perf_counter()

    def show(stage: str) -> None:
        print(f"\r\033[K{name}: {stage} ({time.perf_counter() - started:.1f} s)", end="", file=sys.stderr, flush=True)

    try:
        yield show
    finally:
        print("\r\033[K", end="", file=sys.stderr, flush=True)


def _start_time(text: str) -> float:
    """``--ros-start``: a time stamp a ROS 2 ``builtin_interfaces/Time`` holds (int32 seconds), s."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not 0.0 <= value < 2**31:
        raise argparse.ArgumentTypeError(f"--ros-start must be seconds from 0 to 2147483647, got {text!r}")
    return value


def _joined_values(argv: list[str]) -> list[str]:
    """``--dt -inf`` as ``--dt=-inf``: argparse would take a value such as ``-inf`` or ``-1e-3`` for an option."""
    joined: list[str] = []
    for word in argv:
        if joined and joined[-1] == "--dt" and word.startswith("-") and word != "--":
            joined[-1] = f"--dt={word}"
        else:
            joined.append(word)
    return joined


def _folder(flag: str):
    """The argparse type of an output folder: a path, never the empty string (which would mean "here")."""

    def parse(text: str) -> Path:
        if not text.strip():
            raise argparse.ArgumentTypeError(f"{flag} must name a folder, got {text!r}")
        return Path(text)

    return parse


def _targets(args: argparse.Namespace, arms: int) -> list[tuple[Path, bool]]:
    """Every file (``False``) and folder (``True``) this run writes, known before it plans (``arms``: the
    scenario's)."""
    if args.command == "chart" and arms > 2:
        names = ["charts.json", *([] if args.no_figures else ["charts.png"])]
    elif args.command == "chart":
        names = ["chart.json", *([] if args.no_figures else ["chart.png"])]
    elif args.command == "replay":
        names = ["trajectory.csv", "summary.json"]
    elif arms > 2:
        names = ["trajectory.csv", "summary.json", *([] if args.no_figures else ["charts.png"])]
        names += ["handshakes.json"] * args.handshakes
    else:
        names = ["trajectory.csv", "summary.json", *([] if args.no_figures else ["chart.png", "joints.png"])]
        names += ["animation.gif"] * args.animate + ["handshakes.json"] * (args.handshakes or args.handshake_plan)
        names += ["trajectory_smooth.csv"] * args.smooth + ["joints_smooth.png"] * (args.smooth and not args.no_figures)
    targets = [(args.out / name, False) for name in names]
    if getattr(args, "ros", None) is not None:
        from ..io.ros import ros_targets

        targets += ros_targets(args.ros, arms)
    return targets


def _fault(flag: str):
    """The argparse type of one ``replay`` fault flag (a one-sentence error naming the flag and the value)."""

    def parse(text: str) -> tuple[int, tuple[float, ...]]:
        try:
            return parse_fault(flag, text)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None

    return parse


HANDSHAKE_PLAN_HELP = (
    "plan for handshakes: trajectory.csv is the fastest schedule as run with its handshakes on time "
    "(safe whatever the timing, it never waits for one on time; the next fastest one's if that plan fails "
    "verification); implies --handshakes"
)


def _add_replay(commands) -> None:
    """``replay``: solve, then run the schedule under timing faults (timed, or with handshakes)."""
    text = "replay the solved schedule under timing faults and write the replayed trajectory.csv"
    command = commands.add_parser("replay", help=text, description=text, epilog=EXIT_CODES)
    command.add_argument(
        "scenario", nargs="?", type=Path, help="scenario TOML file (default: the built-in default scenario)"
    )
    command.add_argument("--out", type=_folder("--out"), required=True, help="output folder")
    examples = {"delay": "robot2:0.2", "pause": "robot1:0.4:0.1 (at 0.4 s, for 0.1 s)", "slow": "robot2:0.7"}
    for flag, (fields, meaning) in FAULT_FLAGS.items():
        command.add_argument(
            f"--{flag}",
            action="append",
            default=[],
            type=_fault(flag),
            metavar=f"ROBOT:{fields}",
            help=f"{meaning}, e.g. {examples[flag]}; repeatable",
        )
    command.add_argument("--handshakes", action="store_true", help="stop at the handshakes' wait points when needed")
    command.add_argument(
        "--handshake-plan", action="store_true", help="replay the handshake plan (see solve); implies --handshakes"
    )
    command.add_argument("--quiet", action="store_true", help="show no progress on stderr (shown only on a terminal)")


def _add_study_parser(commands) -> None:
    text = "solve every case of a study (a scenario with keys varied); resumable"
    command = commands.add_parser("study", help=text, description=text, epilog=EXIT_CODES)
    command.add_argument("study", type=Path, help="study TOML file")
    command.add_argument("--out", type=Path, required=True, help="output folder (cases/, results.parquet, ...)")
    command.add_argument("--workers", type=int, default=None, help="local worker processes (default: CPU count)")
    command.add_argument("--scheduler", default=None, help="Dask scheduler address, tcp://HOST:PORT")
    command.add_argument("--no-figures", action="store_true", help="write no PNG figures")


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    # Warnings (a heading in degrees, say) as one line of their own, not Python's source path and code line;
    # restored on return, so that a caller's own warning display stays as it was.
    with warnings.catch_warnings():
        warnings.showwarning = _show_warning
        try:
            return _run(argv)
        except KeyboardInterrupt:  # every output goes through one atomic commit: nothing partial is left behind
            return _fail(EXIT_INTERRUPTED, "interrupted; no output of this run was written")


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    print(f"coordchart: warning: {message}", file=sys.stderr)


def _run(argv: list[str] | None) -> int:
    args = _parser().parse_args(_joined_values(sys.argv[1:] if argv is None else argv))
    if args.command == "study":
        from ..study.command import run

        return run(args)
    if args.command == "solve":
        from ..model.sampling import check_dt

        try:
            check_dt(args.dt, "--dt")
        except ScenarioError as exc:
            return _fail(EXIT_INVALID, str(exc))
        if args.ros is not None:
            from ..io.ros import require_rosbags

            try:
                require_rosbags()
            except ImportError as exc:
                return _fail(EXIT_INVALID, str(exc))
    # Started before numpy and the planner are imported, the worker imports matplotlib meanwhile (on a second
    # core) and is ready to draw when the solve ends.
    worker = FigureWorker.start() if args.command == "solve" and not args.no_figures else None
    with worker or nullcontext():
        return _dispatch(args, worker)


def _dispatch(args: argparse.Namespace, worker: FigureWorker | None) -> int:
    """Run the parsed command (the figure worker already started for ``solve``); returns the exit status."""
    from ..io.files import check_targets

    try:
        arms = _arms_in(args.scenario)
        if args.command != "check":
            check_targets(_targets(args, arms))
        if arms > 2 and args.command in ("check", "chart"):
            return _cell_command(args)
        unknown = _unknown_fault_robot(args, arms) if args.command == "replay" else None
        if unknown is not None:
            return _fail(EXIT_INVALID, unknown)
        if arms > 2 and args.command == "solve":
            return _cell_solve(args, worker)
        if arms > 2 and args.command == "replay":
            return _cell_replay(args)
        scenario = _load(args.scenario)
        if args.command == "check":
            print(f"ok: {scenario.name} is a valid scenario")
            return 0
        if args.command == "chart":
            return _chart(scenario, args)
        if args.command == "replay":
            return _replay(scenario, args)
        return _solve(scenario, args, worker)
    except ScenarioError as exc:
        return _fail(EXIT_INVALID, f"invalid scenario: {exc}")
    except OutputError as exc:
        return _fail(EXIT_INVALID, f"cannot write the outputs: {exc}")
    except NoCoordinationError as exc:
        where = "SCENARIO.toml" if args.scenario is None else str(args.scenario)
        return _fail(EXIT_NO_COORDINATION, f"{exc}; `coordchart chart {where} --out DIR` draws the chart to see why")
    except CoordChartError as exc:
        return _fail(EXIT_PLANNING, f"planning failed: {exc}")
    except OSError as exc:
        return _fail(EXIT_PLANNING, f"cannot write the outputs: {exc.strerror}: {exc.filename}")
    except Exception as exc:
        return _fail(EXIT_PLANNING, f"internal error ({type(exc).__name__}): {exc}")


def _arms_in(path: Path | None) -> int:
    """How many ``[robotN]`` tables a scenario file has (2 for the built-in default; any error is left to the
    command's own reading of the file)."""
    from ...chart.cell import robot_tables
    from ...chart.scenario import read_toml

    if path is None:
        return 2
    try:
        return len(robot_tables(read_toml(path)))
    except ScenarioError:
        return 2


def _cell_command(args: argparse.Namespace) -> int:
    """``check`` and ``chart`` of a cell of more than two arms: every pair's chart."""
    from ...chart.cell import load_cell

    cell = load_cell(args.scenario)
    if args.command == "check":
        print(f"ok: {cell.name} is a valid scenario ({cell.size} arms)")
        return 0
    from ...chart.cell import charts_json, pair_charts
    from ..io.files import commit_all, json_writer
    from ..report.cell import charts_writer

    charts = pair_charts(cell)
    files = [(args.out / "charts.json", json_writer(charts_json(charts)))]
    shown = [(robots, chart) for robots, chart in charts if not chart.is_free()]
    if not args.no_figures and shown:
        files.append((args.out / "charts.png", charts_writer(shown)))
    written = commit_all(files, stale=[args.out / "charts.png"])
    for robots, chart in charts:
        print(f"robot {robots[0]} and robot {robots[1]}: {chart.connectivity().message}")
    _report(written)
    return 0


#: ``coordchart solve`` and ``replay`` options a cell of more than two arms does not take yet.
CELL_UNSUPPORTED = ("animate", "handshake_plan", "smooth")


def _unknown_fault_robot(args: argparse.Namespace, arms: int) -> str | None:
    """One sentence naming the flag and the value of a ``replay`` fault on a robot the scenario does not have."""
    for flag in FAULT_FLAGS:
        for arm, numbers in getattr(args, flag):
            if arm >= arms:
                value = ":".join([f"robot{arm + 1}", *(f"{v:g}" for v in numbers)])
                return f"--{flag} {value}: the scenario has robot1 to robot{arms}"
    return None


def _unsupported_in_cell(args: argparse.Namespace) -> int | None:
    """Exit status 2 with one sentence if the command has an option a cell of more than two arms does not take."""
    unsupported = [f"--{name.replace('_', '-')}" for name in CELL_UNSUPPORTED if getattr(args, name, False)]
    if unsupported:
        return _fail(EXIT_INVALID, f"{', '.join(unsupported)} cannot be used with a cell of more than two arms yet")
    return None


def _cell_solve(args: argparse.Namespace, worker: FigureWorker | None) -> int:
    """``solve`` of a cell of more than two arms: start times that keep every pair clear, refined by the
    time-domain NLP where it gains, verified pair by pair."""
    refused = _unsupported_in_cell(args)
    if refused is not None:
        return refused
    from ...chart.cell import load_cell
    from ..io.files import commit_all
    from ..pipeline.cell import solve_cell

    cell = load_cell(args.scenario)
    plan = solve_cell(cell, dt=args.dt)
    figures = [] if args.no_figures else figures_of(plan, args.out, worker)
    files = plan.outputs(args.out, figures=False, handshakes=args.handshakes, ros=args.ros, ros_start=args.ros_start)
    files.extend(figures)
    written = commit_all(files, stale=[args.out / "charts.png", args.out / "handshakes.json"])
    best = [(value, name) for name, (value, _) in plan.baselines.items() if value is not None]
    baseline = f"{min(best)[0]:.4f} s by {min(best)[1]}" if best else "none collision-free"
    bounds = f"max T_k* {plan.arms_alone_bound:.4f} s, chart lower bound {plan.chart_lower_bound:.4f} s"
    quality = f"gap {100 * plan.optimality_gap:.2f} %, best baseline {baseline}"
    print(
        f"{cell.name}: {plan.duration:.4f} s by {plan.provenance.method} ({cell.size} arms; {bounds}, {quality}), "
        f"min clearance {plan.min_clearance:.4g}, timing margin {1000 * plan.timing_margin:.4g} ms"
    )
    _report(written)
    return 0


def _fail(code: int, message: str) -> int:
    print(f"coordchart: {message}", file=sys.stderr)
    return code


def _load(path: Path | None) -> Scenario:
    from ...chart.scenario import default_scenario_path, load_scenario

    if path is None:
        path = default_scenario_path()
        print(f"using the built-in default scenario {path.stem} ({path})")
    return load_scenario(path)


def _chart(scenario: Scenario, args: argparse.Namespace) -> int:
    from ...chart.coordination import build_chart
    from ...chart.plot import draw_chart
    from ..io.files import commit_all, figure_writer, json_writer

    chart = build_chart(scenario)
    connectivity = chart.connectivity()
    files = [(args.out / "chart.json", json_writer(chart.to_json()))]
    if not args.no_figures:
        files.append((args.out / "chart.png", figure_writer(lambda ax: draw_chart(chart, ax))))
    written = commit_all(files, stale=[args.out / "chart.png"])
    print(connectivity.message)
    _report(written)
    return 0


def _solve(scenario: Scenario, args: argparse.Namespace, worker: FigureWorker | None) -> int:
    from ..io.files import commit_all
    from ..pipeline.solve import solve

    with stage_line(scenario.name, args.quiet) as progress:
        result = solve(
            scenario,
            dt=args.dt,
            smooth=args.smooth,
            handshake_plan=args.handshake_plan,
            progress=progress,
            effort=args.effort,
        )
    # The figures first, so that they are drawn while the other outputs are made.
    figures = [] if args.no_figures else figures_of(result, args.out, worker, args.smooth)
    with_handshakes = args.handshakes or args.handshake_plan
    files = result.outputs(
        args.out, handshakes=with_handshakes, ros=args.ros, smooth=args.smooth, ros_start=args.ros_start
    )
    files.extend(figures)
    if args.animate:
        from ..report.animation import animation_writer, frame_count

        # The GIF takes a while (a fraction of a second per frame): say so before the commit draws it.
        print(f"drawing animation.gif: {frame_count(result)} frames", flush=True)
        files.append((args.out / "animation.gif", animation_writer(result)))
    # An optional output this run does not write must not stay beside its outputs from an earlier run.
    written = commit_all(files, stale=[args.out / name for name in OPTIONAL_OUTPUTS])
    print(
        f"{scenario.name}: {result.duration:.4f} s by {result.method} "
        f"(max(T1*, T2*) {result.arms_alone_bound:.4f} s, chart lower bound {result.chart_lower_bound:.4f} s, "
        f"gap {100 * result.optimality_gap:.2f} %, best baseline {_best_baseline(result)}), "
        f"min clearance {result.verification.min_clearance:.4g}, timing margin {1000 * result.timing_margin:.4g} ms"
    )
    if result.jerk is not None:
        jerk = result.jerk
        alone = " and ".join(f"{t:.4f}" for t in jerk.robot_durations)
        made = jerk.candidate.provenance.steps[0].method
        print(
            f"jerk-limited ({jerk.source}): {jerk.candidate.duration:.4f} s by {made}, "
            f"{1000 * jerk.extra_time:+.1f} ms against {jerk.unlimited.duration:.4f} s without a jerk limit "
            f"(each arm alone: {alone} s)"
        )
    _report(written)
    return 0


def _cell_replay(args: argparse.Namespace) -> int:
    """``replay`` of a cell of more than two arms: its schedule under the faults, timed or with handshakes."""
    refused = _unsupported_in_cell(args)
    if refused is not None:
        return refused
    from ...chart.cell import load_cell
    from .replay import cell_replay_command, command_faults, describe_faults

    cell = load_cell(args.scenario)
    faults = command_faults(args.delay, args.pause, args.slow, cell.size)
    described = describe_faults(args.delay, args.pause, args.slow)
    message, written, collided = cell_replay_command(cell, args.out, faults, described, args.handshakes)
    return _replayed(message, written, collided)


def _replay(scenario: Scenario, args: argparse.Namespace) -> int:
    from .replay import command_faults, describe_faults, replay_command

    faults = command_faults(args.delay, args.pause, args.slow)
    described = describe_faults(args.delay, args.pause, args.slow)
    with stage_line(scenario.name, args.quiet) as progress:
        message, written, collided = replay_command(
            scenario, args.out, faults, described, args.handshakes or args.handshake_plan, args.handshake_plan, progress
        )
    return _replayed(message, written, collided)


def _replayed(message: str, written: list[Path], collided: bool) -> int:
    """Report a replay: its line, the files written, and exit status 4 if it collided."""
    print(message)
    _report(written)
    if collided:
        return _fail(EXIT_COLLIDED, "the replayed run collides: see min_clearance in summary.json")
    return 0


def _best_baseline(result) -> str:
    durations = [(d, name) for name, d in result.baselines.items() if d is not None]
    if not durations:
        return "none possible"
    duration, name = min(durations)
    return f"{duration:.4f} s by {name}"


def _report(paths: list[Path]) -> None:
    print("wrote " + ", ".join(str(p) for p in paths))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
