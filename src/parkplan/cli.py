"""Command-line interface: ``parkplan plan``, ``scenario``, ``bench``, ``batch``, ``figures``.

Bad input ends with one line ``error: <field>: <problem>`` and exit status 2, click's own usage
errors included, and output paths are checked before any planning; a plan that fails (or fails
verification), or a bench whose every trial raised, exits with status 1.
"""

from __future__ import annotations

import math
import os
import sys
from pathlib import Path

import click
import numpy as np

from parkplan.evaluation.engines import EngineError
from parkplan.world.result import SOURCE_RRT, SOURCE_SHORTCUT, SOURCE_TREE
from parkplan.world.scenario import SLOT_KINDS, Scenario, ScenarioError
from parkplan.world.sources import load_source

#: Picture formats ``--plot`` accepts (by extension; none means PNG, as matplotlib does).
PLOT_FORMATS = ("png", "svg", "pdf", "jpg", "jpeg", "eps", "ps", "tif", "tiff")

#: Kernel loading slower than this [s] was probably compilation: only then say so.
SLOW_LOAD_S = 5.0
#: The time budget of ``--stop anytime`` when no --time-limit is given [s].
ANYTIME_S = 1.0

#: click >= 8.2 shows the help of a bare ``parkplan`` through this usage error: keep it so.
_SHOW_HELP = tuple(getattr(click.exceptions, n) for n in ("NoArgsIsHelpError",)
                   if hasattr(click.exceptions, n))  # fmt: skip


class InputError(click.ClickException):
    """Bad input: one line on stderr, exit status 2."""

    exit_code = 2

    def show(self, file=None) -> None:
        click.echo(f"error: {self.message}", err=True)


def _usage_line(err: click.UsageError) -> str:
    """click's usage error as ``<option>: <problem>`` (the field first, as for every bad input)."""
    if isinstance(err, click.MissingParameter) and err.param is not None:
        what = "option" if isinstance(err.param, click.Option) else "argument"
        return f"{_param_name(err.param)}: missing (a required {what})"
    if isinstance(err, click.BadParameter):
        name = err.param_hint if isinstance(err.param_hint, str) else None
        name = name or (_param_name(err.param) if err.param is not None else "value")
        return f"{name}: {_plain(err.message)}"
    if isinstance(err, click.NoSuchOption):
        maybe = f" (did you mean {' or '.join(sorted(err.possibilities))}?)" if err.possibilities else ""
        return f"{err.option_name}: no such option{maybe}"
    if isinstance(err, click.BadOptionUsage):
        return f"{err.option_name}: {_plain(err.message.replace(f'Option {err.option_name!r} ', ''))}"
    unknown_command = getattr(click.exceptions, "NoSuchCommand", ())  # click >= 8.2
    field = "command" if unknown_command and isinstance(err, unknown_command) else "arguments"
    return f"{field}: {_plain(err.message)}"


def _plain(message: str) -> str:
    """click's sentence as this module's problems read: lower case first, no full stop."""
    message = message.rstrip(".")
    return message[:1].lower() + message[1:] if message[1:2].islower() else message


def _param_name(param: click.Parameter) -> str:
    return max(param.opts, key=len) if isinstance(param, click.Option) else param.human_readable_name


class _OneLineErrors:
    """Mixin: click's own usage errors (bad choice, out of range, missing option) in the one-line
    ``error: <option>: <problem>`` form, exit status 2, like the checks of this module."""

    def make_context(self, info_name, args, parent=None, **extra):
        try:
            return super().make_context(info_name, args, parent, **extra)
        except _SHOW_HELP:
            raise
        except click.UsageError as err:
            raise InputError(_usage_line(err)) from None

    def resolve_command(self, ctx, args):
        try:
            return super().resolve_command(ctx, args)
        except click.UsageError as err:
            raise InputError(_usage_line(err)) from None


class _Command(_OneLineErrors, click.Command):
    pass


class _Group(_OneLineErrors, click.Group):
    command_class = _Command


def _check_out_file(option: str, path: str) -> None:
    """Fail before any work if ``path`` cannot be written: empty, no such folder, a folder, no
    permission."""
    if not path.strip():
        raise InputError(f"{option}: empty file name")
    p = Path(path)
    folder = p.parent
    if p.is_dir():
        raise InputError(f"{option}: {path} is a folder, not a file")
    if not folder.is_dir():
        raise InputError(f"{option}: folder {folder} does not exist")
    if not os.access(folder, os.W_OK | os.X_OK) or (p.exists() and not os.access(p, os.W_OK)):
        raise InputError(f"{option}: {path} cannot be written (permission denied)")


def _plot_file(path: str, option: str = "--plot") -> str:
    """The picture ``option`` writes (``.png`` added without an extension), checked up front."""
    if not path.strip():
        raise InputError(f"{option}: empty file name")
    name = Path(path).name
    ext = Path(path).suffix.lower().lstrip(".")
    if not ext and name.startswith(".") and name[1:].lower() in PLOT_FORMATS:  # ".png": no name before it
        raise InputError(f"{option}: {path}: no file name before the extension (for example plan{name})")
    if not ext:
        path += ".png"
    elif ext not in PLOT_FORMATS:
        raise InputError(f"{option}: unsupported picture format .{ext} "
                         f"(use {', '.join('.' + f for f in PLOT_FORMATS)})")
    _check_out_file(option, path)
    return path


def _make_out_dir(option: str, path: str) -> None:
    """Create the output folder ``path`` (and its parents) now, so that a bad one fails before any work."""
    try:
        Path(path).mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise InputError(f"{option}: cannot create folder {path} ({err.strerror})") from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise InputError(f"{option}: folder {path} cannot be written (permission denied)")


#: The settings' fields that ``plan``'s options set, by option.
_OPTION_OF = {"safety_margin": "--safety-margin", "soft_margin": "--soft-margin",
              "time_limit_s": "--time-limit", "max_steps": "--max-steps"}  # fmt: skip


def _as_option(message: str) -> str:
    """A settings error ``field: problem`` as ``--option: problem`` where an option set the field."""
    name, sep, problem = message.partition(":")
    return f"{_OPTION_OF[name]}:{problem}" if sep and name in _OPTION_OF else message


class _Writing:
    """``with _Writing(option, path):`` an output that fails while written (a full disk, a special
    file such as /dev/full) ends with one line naming the option, exit status 2, not a traceback."""

    def __init__(self, option: str, path: str) -> None:
        self.option, self.path = option, path

    def __enter__(self) -> None:
        return None

    def __exit__(self, kind, err, tb) -> bool:
        if isinstance(err, OSError):
            why = err.strerror or str(err)
            raise InputError(f"{self.option}: cannot write {self.path} ({why})") from None
        return False


def load_target(target: str, fmt: str | None = None, vehicle: str | None = None,
                **car: float | None) -> Scenario:  # fmt: skip
    """:func:`parkplan.world.sources.load_source`, with bad input as a one-line error (exit status 2)."""
    try:
        return load_source(target, fmt, vehicle, **car)
    except (ScenarioError, ValueError) as err:
        name, sep, problem = str(err).partition(":")
        field = name.removeprefix("vehicle.")
        if sep and name.startswith("vehicle.") and car.get(field) is not None:  # an option set it
            raise InputError(f"--{field.replace('_', '-')}:{problem}") from None
        raise InputError(str(err)) from None


def _limit(option: str, value: float | None) -> float | None:
    """A motion limit given on the command line: a positive finite number (or not given)."""
    if value is not None and not (math.isfinite(value) and value > 0):
        raise InputError(f"{option}: must be a positive number, got {value:g}")
    return value


def _engine_options(command):
    """``--engine``, ``--scheduler`` and ``--chunk-size``, shared by ``bench`` and ``batch``."""
    command = click.option("--chunk-size", type=int, default=None,
                           help="Trials per task (default: up to 32, at least 8 tasks per worker).")(command)
    command = click.option("--scheduler", default=None,
                           help="Address of a running dask.distributed scheduler (with --engine dask; "
                                "without it a LocalCluster is started).")(command)
    return click.option("--engine", type=click.Choice(["local", "dask"]), default="local", show_default=True,
                        help="local: worker processes on this machine; dask: a Dask cluster "
                             "(pip install 'parkplan[dask]').")(command)


def _option_problem(message: str) -> str:
    """A settings error ``field: problem`` as ``--option: problem``."""
    name, _, problem = message.partition(":")
    option = {"time_limit_s": "--time-limit"}.get(name, "--" + name.replace("_", "-"))
    return f"{option}:{problem}"


def _engine_settings(engine: str, scheduler: str | None, workers: int | None, chunk_size: int | None):
    """The engine the options ask for, checked before any work (Dask installed, sizes at least 1)."""
    from parkplan.evaluation.engines import EngineSettings

    if chunk_size is not None and chunk_size < 1:
        raise InputError(f"--chunk-size: must be at least 1, got {chunk_size}")
    if scheduler is not None and engine != "dask":
        raise InputError("--scheduler: needs --engine dask")
    if engine == "dask":
        import importlib.util

        if importlib.util.find_spec("distributed") is None:
            raise InputError("--engine: dask needs Dask, which is not installed: "
                             "pip install 'parkplan[dask]'")
    try:
        return EngineSettings(engine=engine, workers=workers, scheduler=scheduler, chunk_size=chunk_size)
    except ValueError as err:
        raise InputError(_option_problem(str(err))) from None


def _engine_problem(message: str, scheduler: str | None) -> str:
    """An engine error as ``--option: problem``."""
    if scheduler is not None and message.startswith("scheduler "):
        return f"--scheduler: {message.removeprefix('scheduler ')}"
    return f"--engine: {message}"


@click.group(cls=_Group)
@click.version_option(package_name="parkplan")
def main() -> None:
    """Plan collision-free parking manoeuvres (Feng et al., model-based RRT with imagination)."""


@main.command()
@click.argument("target")
@click.option("--method", type=click.Choice(["model", "rrt"]), default="model", show_default=True,
              help="model: target tree (imagination); rrt: basic RRT to the goal point.")
@click.option("--stop", type=click.Choice(["paper", "early", "anytime"]), default="paper", show_default=True,
              help="paper: check after every 1000 steps; early: stop at the first connection; anytime: keep "
                   "searching until the time limit (default 1 s here) and return the cheapest path.")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True,
              help="Random seed (a non-negative integer).")
@click.option("--max-steps", type=click.IntRange(min=1), default=None, help="RRT step budget.")
@click.option("--time-limit", type=click.FloatRange(min=0, min_open=True), default=None,
              help="Time budget [s].")
@click.option("--format", "fmt", type=click.Choice(["json", "tpcap"]), default=None,
              help="Input format (default: by extension).")
@click.option("--vehicle", type=click.Choice(["default", "tpcap"]), default=None, help="Vehicle preset.")
@click.option("--max-steer-deg", type=click.FloatRange(0, 90, min_open=True, max_open=True), default=None,
              help="Override the steering limit [deg].")
@click.option("--slot", type=click.Choice(SLOT_KINDS), default=None,
              help="Slot kind, overriding the file's and the classifier's.")
@click.option("--out", type=click.Path(dir_okay=False), default=None, help="Write the plan as JSON.")
@click.option("--plot", type=click.Path(dir_okay=False), default=None,
              help="Write a picture: .png (also without an extension), .svg, .pdf, .jpg, .eps, .ps or .tif.")
@click.option("--safety-margin", type=click.FloatRange(min=0), default=None,
              help="Clearance [m] the body keeps from every obstacle (default 0); the verifier checks it.")
@click.option("--no-repair", is_flag=True, default=False,
              help="Leave out the cusp repair (ours: a Hybrid A* route where the RRT part shuffles).")
@click.option("--soft-margin", type=click.FloatRange(min=0), default=None,
              help="Further clearance [m] the shortcuts keep where the lot allows (default 0.2).")
@click.option("--no-shortcut", is_flag=True, default=False,
              help="Leave out the Reeds-Shepp shortcuts after smoothing (the paper's pipeline alone).")
@click.option("--max-speed", type=float, default=None,
              help="Speed limit of the trajectory [m/s] (default 2.5).")
@click.option("--max-accel", type=float, default=None, help="Acceleration limit [m/s^2] (default 1.0).")
@click.option("--max-steer-rate", type=float, default=None, help="Steering-rate limit [rad/s] (default 0.5).")
@click.option("--tpcap-csv", type=click.Path(dir_okay=False), default=None,
              help="Write the trajectory as TPCAP's submission CSV (time, x, y, heading; no header) and "
                   "every column to <name>_full.csv beside it.")
@click.option("--profile", type=click.Path(dir_okay=False), default=None,
              help="Draw speed, steering and steering rate against time (a picture, as --plot).")
@click.option("--comfort", is_flag=True, default=False,
              help="Time the path with 0.6 of the speed, acceleration and steering-rate limits.")
@click.option("--no-trajectory", is_flag=True, default=False, help="Leave out the trajectory stage.")
@click.option("--animate", "animate_out", type=click.Path(dir_okay=False), default=None,
              help="Write an animation of the plan (.gif, or .mp4 with ffmpeg).")
@click.option("--no-timing", is_flag=True, default=False,
              help="Leave the wall-clock figures (*_time_s) out of the --out file: the same inputs and seed "
                   "then write the same file, byte for byte.")
def plan(target, method, stop, seed, max_steps, time_limit, fmt, vehicle, max_steer_deg, slot, out,
         plot, safety_margin, soft_margin, no_repair, no_shortcut, max_speed, max_accel, max_steer_rate,
         tpcap_csv, profile, comfort, no_trajectory, animate_out, no_timing) -> None:
    """Plan, verify and summarise: TARGET is perpendicular, parallel, echelon, a scenario file
    (.json) or a TPCAP case (.csv, read with the TPCAP car)."""
    from dataclasses import replace

    from parkplan.planning.cusp_repair import RepairSettings
    from parkplan.planning.planner import PlannerSettings, warm_up
    from parkplan.planning.planner import plan as run_plan
    from parkplan.planning.shortcut import ShortcutSettings
    from parkplan.trajectory.stage import TrajectorySettings
    from parkplan.verify import verify_result, verify_trajectory

    limits = {"max_speed": _limit("--max-speed", max_speed), "max_accel": _limit("--max-accel", max_accel),
              "max_steer_rate": _limit("--max-steer-rate", max_steer_rate)}
    if no_trajectory and (tpcap_csv or profile or comfort):
        asked = (("--tpcap-csv", tpcap_csv), ("--profile", profile), ("--comfort", comfort))
        used = next(name for name, value in asked if value)
        raise InputError(f"{used}: needs the trajectory stage, which --no-trajectory leaves out")
    if tpcap_csv is not None:
        _check_out_file("--tpcap-csv", tpcap_csv)
    if profile is not None:
        profile = _plot_file(profile, "--profile")
    if out is not None:
        _check_out_file("--out", out)
        if Path(out).resolve() == Path(target).resolve():
            raise InputError(f"--out: {out} is the scenario being planned; write the plan to another file")
    if plot is not None:
        plot = _plot_file(plot)
    if animate_out is not None:
        _animation_file(animate_out)
    scenario = load_target(target, fmt, vehicle, max_steer_deg=max_steer_deg, **limits)
    if slot is not None:  # the same path as a file's ``slot``: the kind is not classified
        scenario = replace(scenario, slot=slot)
    kw = {"method": method, "stop": stop}
    if max_steps is not None:
        kw["max_steps"] = max_steps
    if time_limit is not None or stop == "anytime":
        kw["time_limit_s"] = time_limit if time_limit is not None else ANYTIME_S
    if no_repair:
        kw["repair"] = RepairSettings(enabled=False)
    if no_shortcut:
        kw["shortcut"] = ShortcutSettings(enabled=False)
    if safety_margin is not None:
        kw["safety_margin"] = safety_margin
    if soft_margin is not None:
        kw["soft_margin"] = soft_margin
    if no_trajectory or comfort:
        kind = "comfort" if comfort else "fastest"
        kw["trajectory"] = TrajectorySettings(enabled=not no_trajectory, profile=kind)
    try:
        settings = PlannerSettings(**kw)
    except ValueError as err:  # a field of the settings an option gave: name the option
        raise InputError(_as_option(str(err))) from None
    try:
        load_s = warm_up()  # the kernels' one-time load stays out of the plan's reported time
        result = run_plan(scenario, settings, seed=seed)
    except (ScenarioError, ValueError) as err:
        raise InputError(str(err)) from None
    tol = {"goal_tolerance_xy": settings.goal_tolerance_xy, "goal_tolerance_yaw": settings.goal_tolerance_yaw,
           "margin": settings.safety_margin}
    check = verify_result(scenario, result, **tol) if result.path is not None else None
    traj_check = None
    if result.trajectory is not None:
        traj_check = verify_trajectory(scenario, result.trajectory, **tol)
    _summary(scenario, result, check, load_s)
    if result.trajectory is not None:
        _trajectory_summary(result, traj_check)
    verdict = {} if check is None else {"verified": check.ok, "min_clearance_m": check.min_clearance}
    if traj_check is not None:
        verdict["trajectory_verified"] = traj_check.ok
    if out or animate_out:
        from parkplan.world.planfile import plan_document, write_plan

        document = plan_document(scenario, result, verdict, timing=not no_timing)
    if out:
        with _Writing("--out", out):
            write_plan(out, document)
        click.echo(f"plan written to {out}")
    if tpcap_csv and result.trajectory is not None:
        from parkplan.world.trajectory import write_tpcap_csv

        with _Writing("--tpcap-csv", tpcap_csv):
            written = write_tpcap_csv(result.trajectory, tpcap_csv)
        click.echo(f"trajectory written to {written[0]} and {written[1]}")
    if profile and result.trajectory is not None:
        from parkplan.viz.profile import plot_profile

        with _Writing("--profile", profile):
            plot_profile(result.trajectory, profile, title=scenario.name)
        click.echo(f"profile written to {profile}")
    if plot:
        from parkplan.viz.plotting import plot_plan

        with _Writing("--plot", plot):
            plot_plan(scenario, result, plot)
        click.echo(f"picture written to {plot}")
    if animate_out and result.path is not None:
        from parkplan.world.planfile import plan_from_dict

        with _Writing("--animate", animate_out):
            _render_animation(plan_from_dict(document), animate_out)
    refused = (check is not None and not check.ok) or (traj_check is not None and not traj_check.ok)
    if not result.success or refused:
        sys.exit(1)


def _summary(scenario: Scenario, result, check, load_s: float | None = None) -> None:
    st = result.stats
    kind = st.slot.kind if st.slot is not None else scenario.slot or "no slot kind"
    how = {"file": ", given", "classifier": ", classified"}.get(st.slot.source if st.slot else "", "")
    click.echo(f"scenario   {scenario.name} ({kind}{how})")
    click.echo(f"method     {st.method} (stop rule: {st.stop})")
    click.echo(f"status     {result.status.value}: {st.stop_reason}")
    point = st.method == "rrt"  # basic RRT: the "target tree" is the goal pose alone
    tree = f"target tree {st.target_lines} lines / {st.target_nodes} nodes"
    target = "goal point (basic RRT)" if point else tree
    click.echo(f"steps      {st.rrt_steps} RRT steps, {st.tree_nodes} tree nodes, {target}")
    ms = {k: 1e3 * getattr(st, k) for k in ("total_time_s", "tree_time_s", "plan_time_s", "smooth_time_s")}
    prep = "goal point" if point else "target tree"
    click.echo(f"time       {ms['total_time_s']:.1f} ms total ({prep} {ms['tree_time_s']:.1f} ms, "
               f"search {ms['plan_time_s']:.1f} ms, smoothing {ms['smooth_time_s']:.1f} ms)")
    if load_s is not None:
        hint = " (the first run after installing compiles them)" if load_s > SLOW_LOAD_S else ""
        click.echo(f"           and before it {1e3 * load_s:.0f} ms, once per process, to load the "
                   f"kernels{hint}")
    if st.exit_moves is not None:  # planning.slot_exit
        use = "the path ends with it" if st.exit_used else "the path does not use it"
        click.echo(f"exit       a driver's exit from the slot in {st.exit_moves} moves, found in "
                   f"{1e3 * st.exit_time_s:.0f} ms (of the target tree's time); {use}")
    if result.path is not None:
        p = result.path
        parts = f"{int((p.source == SOURCE_RRT).sum())} RRT"
        if not point:
            cut, tree = int((p.source == SOURCE_SHORTCUT).sum()), int((p.source == SOURCE_TREE).sum())
            goal_side = "driver's exit" if st.exit_used else "target tree"
            parts += (f" + {cut} shortcut" if cut else "") + f" + {tree} {goal_side}"
        click.echo(f"path       {p.length:.2f} m, {p.n_steps} steps ({parts}), {p.cusps_text}, "
                   f"max steering change {p.max_steer_change:.3f} rad")
        if st.shortcut_from is not None or st.shortcut_tightened:
            click.echo(f"shortcut   {_shortcut_text(st)}")
        if st.track_motions > 0:  # planning.tracking: the RRT part ends with motions along a tree line
            click.echo(f"join       the RRT part ends with {st.track_motions} motions tracked along a "
                       "target-tree line (the tracking join), then the line's rest")
    if st.repair is not None:
        click.echo(f"repair     {_repair_text(st)}")
    if check is not None:
        verdict = "passed" if check.ok else "FAILED: " + "; ".join(check.violations[:3])
        gap = check.min_clearance
        clear = f"{gap:.3f} m" if gap < float("inf") else "unbounded: nothing to hit"
        click.echo(f"verifier   {verdict} (min clearance {clear}, "
                   f"end error {check.end_error_xy:.3f} m / {check.end_error_yaw:.4f} rad)")


def _trajectory_summary(result, check) -> None:
    """The trajectory's lines of the summary: duration against the lower bound, the figures TPCAP
    scores, and the verifier's verdict."""
    tr = result.trajectory
    gears = f"{tr.gear_changes} gear change{'' if tr.gear_changes == 1 else 's'}"
    click.echo(f"trajectory {tr.duration:.1f} s (at least {tr.lower_bound:.1f} s for its gear runs at the "
               f"speed and acceleration limits), {gears}, "
               f"max |a| {tr.max_accel:.2f} m/s^2, max |steer rate| {tr.max_steer_rate:.2f} rad/s, "
               f"TPCAP cost {tr.tpcap_cost:.0f}")  # fmt: skip
    verdict = "passed" if check.ok else "FAILED: " + "; ".join(check.violations[:3])
    gap = np.diff(tr.t).max(initial=0.0)
    click.echo(f"           verifier {verdict} (samples at most {gap:.2f} s apart, "
               f"largest gap to its own integration {check.max_pose_error:.1e} m), stage "
               f"{1e3 * result.stats.trajectory_time_s:.1f} ms")  # fmt: skip


def _shortcut_text(st) -> str:
    """What the Reeds-Shepp shortcuts (planning/shortcut.py) did, for the summary."""
    done = []
    if st.shortcut_from is not None:
        where = "the start" if st.shortcut_from == 0 else f"pose {st.shortcut_from}"
        into = "the driver's exit" if st.exit_used else "the target tree"
        done.append(f"from {where} into {into}")
    if st.shortcut_tightened:
        done.append(f"{st.shortcut_tightened} stretch{'es' if st.shortcut_tightened > 1 else ''} tightened")
    return "; ".join(done) + f" (path cost {st.path_cost:.0f}, {1e3 * st.shortcut_time_s:.1f} ms)"


def _repair_text(st) -> str:
    """One line on the cusp repair (parkplan.planning.cusp_repair): what it did to the direction changes."""
    a, b = st.repair.cusps_before, st.repair.cusps_after
    ms = 1e3 * st.repair_time_s
    what = {
        "guided": f"{a} -> {b} direction changes, following a Hybrid A* route",
        "second pass": f"{a} -> {b} direction changes, by the cusp pass run again (no route followed)",
        "kept": f"{a} direction changes kept: no Hybrid A* route made the path better",
        "no guide": f"{a} direction changes kept: Hybrid A* found no route within its budget",
    }[st.repair.outcome]
    return f"{what} ({ms:.1f} ms, in the smoothing time)"


@main.command()
@click.argument("name")
@click.option("--out", type=click.Path(dir_okay=False), required=True, help="Scenario JSON to write.")
@click.option("--vehicle", type=click.Choice(["default", "tpcap"]), default=None, help="Vehicle preset.")
def scenario(name, out, vehicle) -> None:
    """Write a built-in scenario (or convert a TPCAP CSV) to a scenario JSON file."""
    _check_out_file("--out", out)
    sc = load_target(name, None, vehicle)
    with _Writing("--out", out):
        sc.save(out)
    click.echo(f"scenario {sc.name} written to {out} ({len(sc.obstacles)} obstacles)")


@main.command()
@click.option("--scenarios", default="perpendicular,parallel,echelon", show_default=True,
              help="Comma list of built-in names and scenario files (JSON, TPCAP CSV).")
@click.option("--tpcap", "tpcap_dir", type=click.Path(), default=None,
              help="Add every CaseN.csv in this folder (alone unless --scenarios is given).")
@click.option("--methods", default="rrt,model", show_default=True,
              help="Comma list of rrt, model, hybrid-astar and, with the ompl extra, ompl-rrtconnect, "
                   "ompl-rrtstar, ompl-bitstar, ompl-aorrtc.")
@click.option("--trials", type=int, default=200, show_default=True, help="Trials per scenario and method.")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True,
              help="Seed of trial 0 (a non-negative integer); trial i has seed + i.")
@click.option("--stop", type=click.Choice(["paper", "early", "anytime"]), default="paper", show_default=True,
              help="paper: check after every 1000 steps; early: stop at the first connection; anytime: keep "
                   "searching until the time limit (default 1 s here) and return the cheapest path.")
@click.option("--max-steps", type=int, default=None, help="Step budget of every method (default: its own).")
@click.option("--time-limit", type=float, default=None, help="Time budget per trial [s] (default: its own).")
@click.option("--max-steer-deg", type=click.FloatRange(0, 90, min_open=True, max_open=True), default=None,
              help="Steering limit of every scenario's car [deg] (TPCAP cases: 30 unless given).")
@click.option("--workers", type=int, default=None, help="Worker processes (default: all cores).")
@click.option("--out", type=click.Path(file_okay=False), default="bench-out", show_default=True,
              help="Folder for runs.jsonl, summary.json and summary.md.")
@click.option("--no-viewers", is_flag=True, default=False,
              help="Leave out the viewer pages (index.html and viewers/, one plan per scenario and method).")
@click.option("--closed-loop", is_flag=True, default=False,
              help="Drive every scenario in closed loop instead (parkplan simulate): --trials seeds at each "
                   "--noise level; aisle lots (aisle:KIND:N) are explored.")
@click.option("--noise", "noise_levels", default="0,1", show_default=True,
              help="Noise levels of --closed-loop, comma-separated.")
@_engine_options
def bench(scenarios, tpcap_dir, methods, trials, seed, stop, max_steps, time_limit, max_steer_deg, workers,
          out, no_viewers, closed_loop, noise_levels, engine, scheduler, chunk_size) -> None:
    """Run seeded trials of every method on every scenario and compare with the paper's Table 1."""
    from parkplan.evaluation.bench import METHODS, BenchSettings, run_bench

    ctx = click.get_current_context()
    if closed_loop:
        _closed_loop_bench(scenarios, trials, seed, noise_levels, workers, out)
        return
    names = [m.strip() for m in methods.split(",") if m.strip()]
    bad = [m for m in names if m not in METHODS]
    if bad or not names:
        from parkplan.baselines.ompl_baseline import PLANNERS

        hint = ""
        if any(m.startswith("ompl-") and m[5:] in PLANNERS for m in bad):  # known, but OMPL is absent
            hint = "; the OMPL methods need the ompl extra: pip install 'parkplan[ompl]' (Linux wheels)"
        raise InputError(f"--methods: unknown method {', '.join(map(repr, bad)) or '(none given)'} "
                         f"(choose from {', '.join(METHODS)}){hint}")
    for opt, value in (("--trials", trials), ("--max-steps", max_steps), ("--workers", workers)):
        if value is not None and value < 1:
            raise InputError(f"{opt}: must be at least 1, got {value}")
    if time_limit is not None and not time_limit > 0:
        raise InputError(f"--time-limit: must be positive, got {time_limit:g}")
    explicit = ctx.get_parameter_source("scenarios") is not click.core.ParameterSource.DEFAULT
    targets = [s.strip() for s in scenarios.split(",") if s.strip()] if explicit or not tpcap_dir else []
    chosen = _bench_scenarios(targets, tpcap_dir, max_steer_deg)
    try:
        if stop == "anytime" and time_limit is None:
            time_limit = ANYTIME_S
        settings = BenchSettings(trials=trials, seed=seed, stop=stop, max_steps=max_steps,
                                 time_limit_s=time_limit, workers=workers)
    except ValueError as err:  # its messages start with the field's name
        name, problem = str(err).split(":", 1)
        option = {"time_limit_s": "--time-limit"}.get(name, "--" + name.replace("_", "-"))
        raise InputError(f"{option}:{problem}") from None
    engine_settings = _engine_settings(engine, scheduler, workers, chunk_size)
    _make_out_dir("--out", out)
    command = _bench_command(ctx.params, explicit)
    try:
        report = run_bench(chosen, names, settings, out, progress=sys.stderr.isatty(), command=command,
                           engine=engine_settings)
    except EngineError as err:
        raise InputError(_engine_problem(str(err), scheduler)) from None
    n = len(report.records)
    ok = sum(r["success"] for r in report.records)
    click.echo(f"{n} trials in {report.summary['wall_time_s']:.1f} s: {ok} succeeded, {n - ok} failed; "
               f"wrote {', '.join(str(p) for p in report.files.values())}")
    cells = {(c["scenario"], c["method"]): c for c in report.summary["cells"]}
    for r in report.summary["ratios"]:
        click.echo(_ratio_line(r, cells[(r["scenario"], r["method"])], cells[(r["scenario"], r["base"])]))
    if not no_viewers:
        from tqdm import tqdm

        from parkplan.evaluation.viewers import write_viewers

        total = len(chosen) * len(names)
        with tqdm(total=total, desc="viewers", unit="plan", leave=False, disable=None) as bar:
            index = write_viewers(out, chosen, names, settings, report.summary["cells"],
                                  progress=lambda _: bar.update(1))
        click.echo(f"plans to watch: {index}")
    errors = [r for r in report.records if r["status"] == "error"]
    if errors and len(errors) == n:
        click.echo(f"error: every trial raised an error, the first: {errors[0]['error']}", err=True)
        sys.exit(1)


def _closed_loop_bench(scenarios: str, trials: int, seed: int, noise_levels: str, workers: int | None,
                       out: str) -> None:  # fmt: skip
    """``bench --closed-loop``: seeds x noise levels x lots (:mod:`parkplan.evaluation.closed_loop`)."""
    from tqdm import tqdm

    from parkplan.evaluation.closed_loop import Trial, markdown, run_trials, summarise
    from parkplan.world.jsonio import dumps

    try:
        levels = [float(x) for x in noise_levels.split(",") if x.strip()]
    except ValueError:
        raise InputError(f"--noise: comma-separated numbers, got {noise_levels!r}") from None
    if not levels or any(not (math.isfinite(x) and x >= 0) for x in levels):
        raise InputError(f"--noise: numbers of at least 0, got {noise_levels!r}")
    if trials < 1:
        raise InputError(f"--trials: must be at least 1, got {trials}")
    todo = []
    for target in (t.strip() for t in scenarios.split(",") if t.strip()):
        for label, sc, explore in _closed_loop_lots(target):
            group = target if not explore else f"aisle {sc.slot}"
            noises = levels if not explore else levels[-1:]
            todo += [Trial(label, group, sc, x, seed + k, explore) for x in noises for k in range(trials)]
    _make_out_dir("--out", out)
    with tqdm(total=len(todo), desc="closed-loop runs", unit="run", disable=None) as bar:
        records = run_trials(todo, workers or os.cpu_count() or 1, progress=lambda _: bar.update(1))
    rows = summarise(records)
    Path(out, "closed_loop.json").write_text(dumps({"records": records, "summary": rows}, indent=1) + "\n")
    Path(out, "closed_loop.md").write_text(markdown(rows) + "\n")
    click.echo(markdown(rows))
    click.echo(f"wrote {Path(out, 'closed_loop.md')} and {Path(out, 'closed_loop.json')}")


def _closed_loop_lots(target: str) -> list:
    """(label, scenario, explore) of one --scenarios entry of bench --closed-loop."""
    if target.startswith("aisle:"):
        from parkplan.world.aisles import KINDS, aisle_lots

        parts = target.split(":")
        if len(parts) not in (3, 4) or parts[1] not in KINDS or not all(p.isdigit() for p in parts[2:]):
            raise InputError(f"--scenarios: {target}: aisle lots are aisle:KIND:N[:SEED]")
        lots = aisle_lots(parts[1], int(parts[2]), int(parts[3]) if len(parts) == 4 else 0)
        return [(f"{target}#{i}", sc, True) for i, sc in enumerate(lots)]
    chosen = _bench_scenarios([target], None)
    return [(label, sc, False) for label, sc in chosen.items()]


def _ratio_line(r: dict, cell: dict, base: dict) -> str:
    """One scenario's ratio to the base method: over all trials (failed ones with what they spent,
    the meaningful one when a method fails often), then over the successful trials only."""

    def num(value: float | None) -> str:
        return "–" if value is None else f"{value:.1f}"

    def paper(value: float | None) -> str:
        return f" (paper {value:.1f})" if value else ""

    head = f"{r['scenario']}: {r['method']}/{r['base']}"
    line = (f"{head} average time {num(r['time_ratio_all'])}{paper(r['paper_time_ratio'])}, "
            f"average steps {num(r['steps_ratio_all'])}{paper(r['paper_steps_ratio'])} over all trials")
    none = [c["method"] for c in (cell, base) if c["successes"] == 0]
    if none:
        return line + f"; no ratio over successes: {' and '.join(none)} succeeded in no trial"
    return line + f"; over successes only {num(r['time_ratio'])} and {num(r['steps_ratio'])}"


def _bench_scenarios(targets: list[str], tpcap_dir: str | None, max_steer_deg: float | None = None) -> dict:
    """The scenarios by label, every car with ``max_steer_deg`` when given; a problem names the
    option it came from."""
    from dataclasses import replace

    from parkplan.evaluation.bench import resolve_scenarios

    chosen = {}
    if targets or not tpcap_dir:
        try:
            chosen = resolve_scenarios(targets)
        except ValueError as err:
            raise InputError(f"--scenarios: {err}") from None
    if tpcap_dir:
        try:
            cases = resolve_scenarios([], tpcap_dir)
        except ValueError as err:
            raise InputError(f"--tpcap: {err}") from None
        clash = sorted(set(cases) & set(chosen))
        if clash:
            raise InputError(f"--tpcap: {', '.join(clash)} also given in --scenarios")
        chosen.update(cases)
    if max_steer_deg is not None:
        chosen = {k: replace(sc, vehicle=replace(sc.vehicle, max_steer_deg=max_steer_deg))
                  for k, sc in chosen.items()}  # fmt: skip
    return chosen


def _bench_command(params: dict, scenarios_given: bool) -> str:
    """The command line that reproduces this run, every option spelled out."""
    import shlex

    parts = ["parkplan", "bench"]
    for key, value in params.items():
        if value is None or (key == "scenarios" and not scenarios_given and params.get("tpcap_dir")):
            continue
        flag = "--tpcap" if key == "tpcap_dir" else "--" + key.replace("_", "-")
        parts += [flag, str(value)]
    return shlex.join(parts)


@main.command()
@click.argument("inputs", nargs=-1, required=True)
@click.option("--out", type=click.Path(file_okay=False), required=True,
              help="The dataset folder (Parquet part files and _meta.json).")
@click.option("--methods", default="model", show_default=True,
              help="Comma list of rrt, model, hybrid-astar and, with the ompl extra, ompl-*.")
@click.option("--trials", type=int, default=1, show_default=True,
              help="Seeds per problem and method: seed, seed + 1, ...")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True,
              help="The first seed (a non-negative integer).")
@click.option("--stop", type=click.Choice(["paper", "early", "anytime"]), default="early", show_default=True,
              help="early: stop at the first connection; paper: check after every 1000 steps; anytime: "
                   "keep searching until the time limit (default 1 s here) and return the cheapest path.")
@click.option("--max-steps", type=int, default=None, help="Step budget per trial (default: the method's).")
@click.option("--time-limit", type=float, default=None, help="Time budget per trial [s] (default: its own).")
@click.option("--workers", type=int, default=None,
              help="Worker processes (local engine, or the dask LocalCluster; default: all cores).")
@_engine_options
@click.option("--resume", is_flag=True, help="Finish the dataset at --out: plan only what it lacks.")
@click.option("--overwrite", is_flag=True, help="Replace the dataset at --out.")
def batch(inputs, out, methods, trials, seed, stop, max_steps, time_limit, workers, engine, scheduler,
          chunk_size, resume, overwrite) -> None:
    """Plan every problem of INPUTS and write one verified row per (problem, method, seed) to a Parquet
    dataset. INPUTS: scenario files (.json), TPCAP cases (.csv), folders of them, built-in lot names,
    and generated sets generate:KIND:N[:seed=S] (KIND perpendicular, parallel or echelon)."""
    from parkplan.evaluation.batch import BatchSettings, DatasetError, import_pyarrow, resolve_inputs
    from parkplan.evaluation.batch import run_batch as run

    if resume and overwrite:
        raise InputError("--overwrite: cannot be given with --resume (resume keeps the dataset, overwrite "
                         "replaces it)")
    for opt, value in (("--trials", trials), ("--max-steps", max_steps), ("--workers", workers)):
        if value is not None and value < 1:
            raise InputError(f"{opt}: must be at least 1, got {value}")
    if time_limit is not None and not time_limit > 0:
        raise InputError(f"--time-limit: must be positive, got {time_limit:g}")
    names = tuple(m.strip() for m in methods.split(",") if m.strip())
    try:
        settings = BatchSettings(methods=names, trials=trials, seed=seed, stop=stop, max_steps=max_steps,
                                 time_limit_s=ANYTIME_S if stop == "anytime" and time_limit is None
                                 else time_limit)
    except ValueError as err:
        raise InputError(_option_problem(str(err))) from None
    engine_settings = _engine_settings(engine, scheduler, workers, chunk_size)
    try:
        import_pyarrow()
    except ImportError as err:
        raise InputError(f"--out: {err}") from None
    try:
        problems = resolve_inputs(inputs)
    except ValueError as err:
        raise InputError(f"INPUTS: {err}") from None
    ctx = click.get_current_context()
    command = _batch_command(ctx.params)
    try:
        report = _run_batch_with_bar(run, problems, out, settings, engine_settings, resume, overwrite,
                                     command, list(inputs))
    except DatasetError as err:
        raise InputError(f"--out: {err}") from None
    except EngineError as err:
        raise InputError(_engine_problem(str(err), scheduler)) from None
    except KeyboardInterrupt:
        click.echo(f"interrupted: the dataset {out} keeps every part written; run the same command with "
                   "--resume to finish it", err=True)
        sys.exit(130)
    _batch_summary(report, out)
    if report.errors:
        click.echo(f"error: {report.errors} trials ended in an error (see the rows' error column)", err=True)
        sys.exit(1)


def _run_batch_with_bar(run, problems, out, settings, engine, resume, overwrite, command, inputs):
    """``run_batch`` with a progress bar (rate and ETA) on stderr when it is a terminal."""
    from tqdm import tqdm

    bar = tqdm(desc="batch", unit="run", file=sys.stderr, disable=not sys.stderr.isatty(), smoothing=0.05)
    failed = 0

    def on_row(row: dict) -> None:
        nonlocal failed
        failed += not row["success"]
        bar.update()
        bar.set_postfix(failed=failed, refresh=False)

    def on_start(n: int) -> None:
        bar.reset(total=n)

    with bar:
        return run(problems, out, settings, engine, resume=resume, overwrite=overwrite, command=command,
                   inputs=inputs, on_row=on_row, on_start=on_start)


def _batch_summary(r, out: str) -> None:
    from parkplan.evaluation.batch import mib

    if r.planned == 0:
        click.echo(f"nothing to plan: every run is already in {out} ({r.skipped} rows)")
        return
    fails = ", ".join(f"{k} {v}" for k, v in sorted(r.statuses.items()) if k != "success")
    before = f"; {r.skipped} already there" if r.skipped else ""
    click.echo(f"batch      {r.planned} runs of {r.problems} problems: {r.successes} succeeded, "
               f"{r.planned - r.successes} failed{f' ({fails})' if fails else ''}; "
               f"verified {r.verified} of {r.paths} paths{before}")
    click.echo(f"throughput {r.problems_per_s:.2f} problems/s, {r.planned / r.wall_time_s:.2f} runs/s "
               f"({r.wall_time_s:.1f} s wall; {r.engine}, chunks of {r.chunk_size}, scheduling overhead "
               f"{100 * r.overhead:.2f} % of task time, the tasks got {r.cpu_share:.2f} of a core each)")
    workers = sorted(r.worker_peak_rss.values())
    each = ", ".join(mib(v) for v in workers) if len(workers) <= 8 else f"at most {mib(workers[-1])}"
    click.echo(f"memory     peak RSS driver {mib(r.driver_peak_rss)}, workers {each or '-'}")
    click.echo(f"dataset    {out}: {r.parts} part files; load with pandas.read_parquet({str(out)!r})")


def _batch_command(params: dict) -> str:
    import shlex

    parts = ["parkplan", "batch", *params["inputs"]]
    for key, value in params.items():
        if key == "inputs" or value is None or value is False:
            continue
        parts += ["--" + key.replace("_", "-")] + ([] if value is True else [str(value)])
    return shlex.join(parts)


@main.command()
@click.option("--out", type=click.Path(file_okay=False), default="figures", show_default=True,
              help="Directory for the PNG (and SVG) files.")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True,
              help="First seed of the seeded runs (a non-negative integer).")
@click.option("--no-svg", is_flag=True, help="PNG only.")
@click.option("--comparison", is_flag=True,
              help="Instead: every installed planner's path on each built-in lot (comparison_<lot>.png).")
def figures(out, seed, no_svg, comparison) -> None:
    """Draw the paper's figures 3 to 9 from seeded runs (a few minutes: basic RRT is slow)."""
    from parkplan.evaluation.figures import make_figures

    _make_out_dir("--out", out)  # minutes of planning must not end on a folder that cannot be made
    if comparison:
        from parkplan.evaluation.comparison import comparison_figure
        from parkplan.evaluation.figures import scenarios_of_paper

        svg = not no_svg
        paths = [p for sc in scenarios_of_paper() for p in comparison_figure(sc, out, seed=seed, svg=svg)]
    else:
        paths = make_figures(out, seed=seed, svg=not no_svg)
    for path in paths:
        click.echo(f"wrote {path}")


def _animation_file(path: str) -> None:
    """An animation file's type and folder, checked before any work."""
    if not path.strip():
        raise InputError("--animate: empty file name")
    if Path(path).suffix.lower() not in (".gif", ".mp4"):
        raise InputError(f"--animate: {path}: the animation file must end in .gif or .mp4")
    _check_out_file("--animate", path)


def _read_plan(source: str):
    from parkplan.world.planfile import PlanFileError, read_plan

    try:
        return read_plan(source)
    except PlanFileError as err:
        raise InputError(str(err)) from None


def _render_animation(plan_file, out: str, timeline=None, **options) -> None:
    """Render with a progress bar; a missing encoder or bad option is a one-line error."""
    from tqdm import tqdm

    from parkplan.viz.animation import AnimationSettings, EncoderMissing, animate_plan

    try:
        settings = AnimationSettings(**options)
    except ValueError as err:  # its fields are the options' names
        name, problem = str(err).split(":", 1)
        raise InputError(f"--{name.replace('_', '-')}:{problem}") from None
    with tqdm(desc="frames", unit="frame", leave=False, disable=None) as bar:
        def tick(i: int, n: int) -> None:
            bar.total = n
            bar.update(1)

        try:
            n = animate_plan(plan_file, out, settings, progress=tick, timeline=timeline)
        except EncoderMissing as err:
            raise InputError(f"--out: {err}") from None
        except ValueError as err:
            raise InputError(str(err)) from None
    click.echo(f"animation written to {out} ({n} frames)")


@main.command()
@click.argument("plan_file", metavar="PLAN.json")
@click.option("--out", type=click.Path(dir_okay=False), required=True,
              help="Animation to write: .gif (Pillow) or .mp4 (ffmpeg).")
@click.option("--speedup", type=float, default=1.0, show_default=True,
              help="Plan seconds per second of animation (1 = real time).")
@click.option("--fps", type=int, default=10, show_default=True, help="Frames per second.")
@click.option("--dpi", type=int, default=90, show_default=True, help="Frame resolution.")
@click.option("--target-tree", is_flag=True, help="Draw the target tree's lines.")
@click.option("--rrt-tree", is_flag=True, help="Draw the RRT tree.")
def animate(plan_file, out, speedup, fps, dpi, target_tree, rrt_tree) -> None:
    """Animate a plan file (from parkplan plan --out): the car moving along the path, with its
    speed and steering."""
    if Path(out).suffix.lower() not in (".gif", ".mp4"):
        raise InputError(f"--out: {out}: the animation file must end in .gif or .mp4")
    _check_out_file("--out", out)
    plan_doc = _read_plan(plan_file)
    if plan_doc.path is None:
        raise InputError(f"{plan_file}: the plan has no path to animate (status {plan_doc.status})")
    with _Writing("--out", out):
        _render_animation(plan_doc, out, speedup=speedup, fps=fps, dpi=dpi, target_tree=target_tree,
                          search_tree=rrt_tree)


@main.command()
@click.argument("plan_file", metavar="PLAN.json")
@click.option("--out", type=click.Path(dir_okay=False), required=True, help="HTML page to write.")
@click.option("--title", default=None, help="Page title (default: the scenario's name).")
def view(plan_file, out, title) -> None:
    """Write one self-contained HTML page of a plan file: play, scrub, speed and steering,
    trees, zoom and pan, the verdict and stats. It opens from the file, offline."""
    import json

    from parkplan.viz.pages import write_viewer

    if Path(out).suffix.lower() not in (".html", ".htm"):
        raise InputError(f"--out: {out}: the page must end in .html")
    _check_out_file("--out", out)
    _read_plan(plan_file)  # validated; the page embeds the document as written
    with _Writing("--out", out):
        size = write_viewer(out, json.loads(Path(plan_file).read_text(encoding="utf-8-sig")), title)
    click.echo(f"viewer written to {out} ({size / 1e3:.0f} kB)")


@main.command()
@click.argument("target", required=False, default="perpendicular")
@click.option("--host", default="127.0.0.1", show_default=True,
              help="Address to listen on (this machine only unless you give another).")
@click.option("--port", type=click.IntRange(0, 65535), default=8000, show_default=True, help="Port.")
@click.option("--workers", type=click.IntRange(min=1), default=None,
              help="Planner processes (default: all cores).")
@click.option("--max-time-limit", type=click.FloatRange(min=0, min_open=True), default=10.0,
              show_default=True,
              help="Largest time budget a request may ask for [s].")
@click.option("--format", "fmt", type=click.Choice(["json", "tpcap"]), default=None,
              help="Input format (default: by extension).")
@click.option("--vehicle", type=click.Choice(["default", "tpcap"]), default=None, help="Vehicle preset.")
def serve(target, host, port, workers, max_time_limit, fmt, vehicle) -> None:
    """Run the planner page on a local web server: drag the start, the goal or obstacles and see
    the new plan when you let go. TARGET (default perpendicular) is the lot it opens on."""
    from parkplan.web.server import ServeSettings
    from parkplan.web.server import serve as run_server

    scenario = load_target(target, fmt, vehicle)
    kw = {"host": host, "port": port, "max_time_limit_s": max_time_limit}
    if workers is not None:
        kw["workers"] = workers
    try:
        settings = ServeSettings(**kw)
    except ValueError as err:
        raise InputError(str(err)) from None
    _check_listen(host, port)
    if host not in ("127.0.0.1", "localhost", "::1"):
        click.echo(f"warning: listening on {host}: anyone who can reach this machine can plan here", err=True)
    click.echo(f"parkplan planner on http://{host}:{port}/ "
               f"({settings.workers} planner processes; Ctrl-C stops)")
    run_server(scenario, settings)


def _aisle_target(target: str, vehicle: str | None) -> Scenario:
    """``aisle:KIND[:SEED]``: a generated aisle lot (:mod:`parkplan.world.aisles`)."""
    from parkplan.geometry.vehicle import TPCAP_VEHICLE, Vehicle
    from parkplan.world.aisles import KINDS, aisle_lot

    parts = target.split(":")
    if len(parts) not in (2, 3) or parts[1] not in KINDS or (len(parts) == 3 and not parts[2].isdigit()):
        raise InputError(f"{target}: an aisle lot is aisle:KIND[:SEED], KIND one of {', '.join(KINDS)}, "
                         "SEED a whole number")
    seed = int(parts[2]) if len(parts) == 3 else 0
    car = TPCAP_VEHICLE if vehicle == "tpcap" else Vehicle()
    return aisle_lot(parts[1], np.random.default_rng(seed), vehicle=car, name=target)


def _check_listen(host: str, port: int) -> None:
    """Fail before the planners start if ``host:port`` cannot be listened on."""
    import socket

    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    except socket.gaierror as err:
        raise InputError(f"--host: {host}: {err.strerror}") from None
    family, kind, _, _, address = infos[0]
    with socket.socket(family, kind) as sock:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as uvicorn does
        try:
            sock.bind(address)
        except OSError as err:
            raise InputError(f"--port: cannot listen on {host}:{port} ({err.strerror})") from None


@main.command()
@click.argument("target")
@click.option("--noise", type=float, default=1.0, show_default=True,
              help="Noise level: 1 is 5 cm and 1 deg on the measured pose with actuator noise; 0 none.")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True, help="Seed of the run.")
@click.option("--crossing", type=click.FloatRange(min=0, min_open=True), default=None,
              help="A pedestrian crosses the path ahead at this speed [m/s], from 1 s on.")
@click.option("--out", type=click.Path(dir_okay=False), default=None, help="Write the run as JSON.")
@click.option("--animate", "animate_out", type=click.Path(dir_okay=False), default=None,
              help="Write an animation of the executed run (.gif or .mp4).")
@click.option("--format", "fmt", type=click.Choice(["json", "tpcap"]), default=None,
              help="Input format (default: by extension).")
@click.option("--vehicle", type=click.Choice(["default", "tpcap"]), default=None, help="Vehicle preset.")
@click.option("--explore", is_flag=True, default=False,
              help="The parked cars are unknown: drive the aisle, map it, find a free stall and park "
                   "(TARGET an aisle lot: a file, or aisle:KIND[:SEED]).")
def simulate(target, noise, seed, crossing, out, animate_out, fmt, vehicle, explore) -> None:
    """Drive a plan in closed loop: a car with actuator lags and noisy sensors tracks the
    trajectory, replans on the way and parks. TARGET as for plan, or aisle:KIND[:SEED] (a
    generated aisle of 20-40 stalls)."""
    from parkplan.sim.report import crossing_walker, run_document, summary_lines

    if not (math.isfinite(noise) and noise >= 0):
        raise InputError(f"--noise: must be a finite number of at least 0, got {noise:g}")
    if out:
        _check_out_file("--out", out)
    if animate_out:
        _animation_file(animate_out)
    if target.startswith("aisle:"):
        scenario = _aisle_target(target, vehicle)
    else:
        scenario = load_target(target, fmt, vehicle)
    if explore and not {"rows", "aisle"} <= set(scenario.meta):
        raise InputError(f"--explore: {target} is not an aisle lot (its layout of rows and aisle is "
                         "missing); use aisle:KIND[:SEED] or a file written from parkplan.world.aisles")
    from parkplan.planning.planner import warm_up
    from parkplan.sim.car import CarSettings
    from parkplan.sim.run import SimSettings
    from parkplan.sim.run import simulate as run_sim

    warm_up()
    movers = (crossing_walker(scenario, crossing, seed),) if crossing else ()
    sim = SimSettings(car=CarSettings().scaled(noise))
    if explore:
        from parkplan.sim.explore import ExploreSettings
        from parkplan.sim.explore import explore as run_explore

        run = run_explore(scenario, ExploreSettings(sim=sim), seed=seed, movers=movers)
    else:
        run = run_sim(scenario, sim, seed=seed, movers=movers)
    for line in summary_lines(run):
        click.echo(line)
    if out:
        from parkplan.world.jsonio import dumps

        Path(out).write_text(dumps(run_document(scenario, run, noise, seed), indent=1) + "\n")
        click.echo(f"run written to {out}")
    if animate_out and len(run.t) > 1:
        from parkplan.sim.report import run_timeline, run_view

        _render_animation(run_view(scenario, run), animate_out, timeline=run_timeline(run))
    if not run.parked:
        sys.exit(1)


if __name__ == "__main__":
    main()
