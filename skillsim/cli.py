"""The ``skillsim`` command line: parse, call the library, print. Lengths on the command line
and in printed tables are in mm; everything inside is SI.

Bad input ends with a one-line ``skillsim: error: ...`` on stderr and exit code 2.
"""

from __future__ import annotations

import dataclasses
import os
import sys
import tempfile
import traceback
from collections.abc import Callable
from pathlib import Path

import click
import mujoco

from skillsim import interrupts, terminal, trial
from skillsim import scenario as scenario_mod
from skillsim.config import SkillsimError, to_dict
from skillsim.guidance import guidance_overrides
from skillsim.outputs import check_folder, check_outputs, write_folder, write_json
from skillsim.policy import GUIDANCE, GuidanceConfig
from skillsim.scenario import MAX_DURATION_S, check_duration
from skillsim.session import Session, SessionConfig, SimulationDiverged, config_dict, trial_config
from skillsim.session import run as run_session
from skillsim.skillnet.checkpoint import load_checkpoint
from skillsim.skillnet.model import SkillNetConfig
from skillsim.trainee import PROFILES, hand_overrides
from skillsim.transfer import PaperTransferConfig, SkillTransferConfig


def option(*names: str, **kwargs):
    """``click.option`` that shows its default in the help when it has one."""
    return click.option(*names, show_default="default" in kwargs, **kwargs)


def _check_duration(
    ctx: click.Context, param: click.Parameter, value: float | None
) -> float | None:
    return value if value is None else check_duration(value, "--duration")


def _names(ctx: click.Context, param: click.Parameter, value: str) -> tuple[str, ...]:
    """A comma-separated list as a tuple of its non-empty names."""
    return tuple(name.strip() for name in value.split(",") if name.strip())


#: options shared by several commands
PATH = click.Path(path_type=Path)
seed_option = option("--seed", type=click.IntRange(min=0), default=0)
weights_option = option("--weights", type=PATH, help="A SkillNet checkpoint.")
workers_option = option("--workers", type=click.IntRange(1, 64), default=2, help="Processes.")
scenario_option = option("--scenario", default="squiggly", help="Built-in name or .toml path.")
mentor_option = option(
    "--mentor",
    default=GuidanceConfig.mentor,
    help="A library mentor (TASK-expert or TASK-right, TASK a built-in scenario) or a "
    ".csv/.npy file of positions (m, 30 Hz) whose first 20 s are the window.",
)


def hand_option(default: str):
    """``--hand``, one of the named profiles."""
    return option("--hand", type=click.Choice(sorted(PROFILES)), default=default)


def duration_option(help: str):
    """``--duration`` in simulated seconds, checked by the scenario's rule."""
    return option("--duration", type=float, callback=_check_duration, help=help)


def json_option(what: str):
    """``--json PATH`` (``-``: standard output); ``what`` starts its help."""
    dash = click.Path(path_type=Path, allow_dash=True)
    return option("--json", "json_path", type=dash, help=f"{what} ('-': standard output).")


def _write_folder(out: Path, write: Callable[[Path], list[Path]]) -> None:
    """Fill the folder ``out`` with the files ``write(folder)`` makes (Ctrl-C and SIGTERM held
    until they are complete) and name them."""
    with interrupts.held():
        written = write_folder(out, write)
    terminal.stderr.print(f"written: {', '.join(p.name for p in written)} in {out}")


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="skillsim")
def cli() -> None:
    """Simulated mentor-trainee haptic training on a Phantom Premium (MuJoCo)."""


@cli.command()
@scenario_option
@hand_option("right")
@option(
    "--guidance",
    default="skill",
    help=f"One of {', '.join(GUIDANCE)}; or module:attr (a GuidancePolicy subclass or a "
    "function observation -> force in N); or a Stable-Baselines3 .zip trained on "
    "skillsim/Guidance-v0 (extra 'rl').",
)
@mentor_option
@option("--stiffness", type=float, help="K of the paper and fixture springs, N/m (all axes) [100].")
@option("--damping", type=float, help="B of the skill, damping and canceller policies, N s/m [40].")
@weights_option
@duration_option(f"Simulated seconds, 1 to {MAX_DURATION_S:g} [default: the scenario's].")
@seed_option
@option("--record", type=PATH, help="Write a Rerun recording (.rrd).")
@json_option("Write the figures as JSON")
@option("--spawn", is_flag=True, help="Open the Rerun viewer on the recording.")
@option("--tremor-amp", type=float, help="Tremor RMS at the tip, mm.")
@option("--tremor-hz", type=float, help="Tremor centre frequency, Hz.")
@option("--noise", type=float, help="High-frequency jitter RMS at the tip, mm.")
@option("--delay", type=float, help="Visuomotor delay, s.")
@option(
    "--hand-param",
    "hand_params",
    multiple=True,
    metavar="KEY=VALUE",
    help="Set any hand parameter in SI units (a field of skillsim.trainee.HandProfile); "
    "repeatable.",
)
def run(
    scenario: str,
    hand: str,
    guidance: str,
    mentor: str,
    stiffness: float | None,
    damping: float | None,
    weights: Path | None,
    duration: float | None,
    seed: int,
    record: Path | None,
    json_path: Path | None,
    spawn: bool,
    hand_params: tuple[str, ...],
    **hand_flags: float | None,
) -> None:
    """Simulate one trial and print its figures. --record also saves the resolved config as
    NAME.config.json beside the recording. A diverged or interrupted run (Ctrl-C, SIGTERM)
    writes what was asked for of the samples before it, marked "diverged" or "interrupted"."""
    task = scenario_mod.load(scenario)
    profile = hand_overrides(task.hand(PROFILES[hand]), hand_flags, hand_params)
    guides = guidance_overrides(mentor, stiffness, damping, weights)
    config = SessionConfig(task, hand, profile, guidance=guidance, guidance_config=guides)
    config = dataclasses.replace(config, seed=seed, duration_s=duration)
    session = Session(config)  # builds the policy: its weights, mentor, user code
    if spawn and record is None:
        record = Path(tempfile.mkdtemp(prefix="skillsim-")) / "run.rrd"
    trial.check_outputs(record, json_path)
    with terminal.progress("simulating", "samples", config.n_samples) as update:
        outcome = trial.run(session, progress=lambda done, _: update(done))
    trial.finish(outcome, record, json_path)
    terminal.console_for(json_path).print(terminal.run_table(outcome.figures))
    if record is not None:
        terminal.stderr.print(f"recording: {record}")
    if spawn:
        terminal.spawn_viewer(record)


@cli.command()
@option(
    "--data",
    "data_spec",
    default="synthetic",
    help="'synthetic' or 'jigsaws:PATH' (a JIGSAWS task folder or their parent).",
)
@option(
    "--split",
    type=click.Choice(["louo", "loso"]),
    default="louo",
    help="JIGSAWS evaluation: Leave One User Out or Leave One SuperTrial Out.",
)
@option("--out", type=PATH, default=Path("skillnet-run"), help="Folder for the checkpoint.")
@seed_option
@option("--epochs", type=click.IntRange(min=1, max=1000), help="Maximum epochs [default: 40].")
@option("--subjects", type=click.IntRange(4, 2000), default=150, help="Per class, for training.")
@option("--test-subjects", type=click.IntRange(1, 2000), default=100, help="Per class, held out.")
@workers_option
@option(
    "--columns",
    default="20,21,22",
    help="JIGSAWS: the one-based x,y,z columns (default: the master right tool tip).",
)
@option("--report", is_flag=True, help="Print the reference classifier beside SkillNet.")
@option("--no-cache", is_flag=True, help="Regenerate the synthetic cohort.")
def train(
    data_spec: str,
    split: str,
    out: Path,
    seed: int,
    epochs: int | None,
    subjects: int,
    test_subjects: int,
    workers: int,
    columns: str,
    report: bool,
    no_cache: bool,
) -> None:
    """Train SkillNet and write a checkpoint with its JSON."""
    from skillsim import cohort
    from skillsim.skillnet import train as training
    from skillsim.skillnet.checkpoint import save_checkpoint
    from skillsim.skillnet.data import parse_columns, read_jigsaws

    check_folder(out)
    config = training.TrainConfig(seed=seed, **({"epochs": epochs} if epochs else {}))
    fit = training.fitter(config, terminal.progress)
    if data_spec == "synthetic":
        sets = cohort.synthetic_sets(
            seed, subjects, test_subjects, workers, not no_cache, terminal.progress
        )
        run = training.train_held_out(sets, config, fit)
    elif data_spec.startswith("jigsaws:"):
        trials = read_jigsaws(Path(data_spec.removeprefix("jigsaws:")), parse_columns(columns))
        run = training.train_folds(trials, split, data_spec, config, fit)
    else:
        raise SkillsimError(f"--data {data_spec!r}: expected 'synthetic' or 'jigsaws:PATH'")
    meta = run.meta(config, "skillsim " + " ".join(sys.argv[1:]))
    with interrupts.held():
        weights, info = write_folder(
            out, lambda folder: list(save_checkpoint(run.model, folder / "skillnet", meta))
        )
    terminal.stdout.print(terminal.accuracy_table(run.rows, report))
    best = run.history.best_epoch
    terminal.stderr.print(f"checkpoint: {weights} (+ {info.name}); best epoch {best}")


@cli.command()
@click.argument("file", required=False, type=PATH)
@option("--scenario", help="Simulate this scenario [default: squiggly].")
@hand_option("right")
@seed_option
@duration_option("Simulated seconds [default: the scenario's].")
@weights_option
@option(
    "--stride",
    type=click.IntRange(min=1),
    default=SkillNetConfig.window,
    help="Samples between window starts (the window length: back-to-back 20 s windows).",
)
@json_option("Write the result")
def assess(
    file: Path | None,
    scenario: str | None,
    hand: str,
    seed: int,
    duration: float | None,
    weights: Path | None,
    stride: int,
    json_path: Path | None,
) -> None:
    """Expert probability of 20 s windows: of a simulated trial, or of FILE (.csv or .npy,
    T x 3 positions in m at 30 Hz). The overall figure is the mean over the windows."""
    from skillsim.skillnet.data import assess as assess_windows
    from skillsim.skillnet.data import check_positions, read_positions

    if file is not None and scenario is not None:
        raise SkillsimError("give either FILE or --scenario, not both")
    model, _ = load_checkpoint(weights)
    window = model.config.window
    if file is not None:
        positions, source = read_positions(file, window), str(file)
    else:
        scenario = scenario or "squiggly"
        config = trial_config(scenario, hand, seed=seed, duration_s=duration)
        source = f"simulated {scenario}, {hand} hand, seed {seed}"
    check_outputs({"--json": json_path}, allow_stdout=("--json",))
    if file is None:
        positions = check_positions(run_session(config).measured, window, f"--scenario {scenario}")
    result = assess_windows(model, positions, stride)
    terminal.console_for(json_path).print(terminal.assessment_table(result, source))
    if json_path is not None:
        write_json(json_path, {**result, "source": source, "weights": str(weights or "default")})


@cli.command()
@scenario_option
@hand_option("left")
@option("--method", type=click.Choice(["paper", "skill"]), default="skill")
@mentor_option
@seed_option
@option(
    "--start",
    type=click.FloatRange(min=0),
    default=20.0,
    help="Start of the trainee's 20 s window in the simulated trial, s.",
)
@weights_option
@option("--record", type=PATH, help="Write N, C, low-pass as .rrd.")
@json_option("Write the figures")
def transfer(
    scenario: str,
    hand: str,
    method: str,
    mentor: str,
    seed: int,
    start: float,
    weights: Path | None,
    record: Path | None,
    json_path: Path | None,
) -> None:
    """Enhance one 20 s window of a simulated trainee with a mentor's skill; print the measures
    of N, C and a zero-phase low-pass of N at the same max deviation."""
    from skillsim import mentors
    from skillsim import transfer as transfer_mod

    model, _ = load_checkpoint(weights)
    window, rate = model.config.window, model.config.rate_hz
    trainee = trial.TraineeWindow.of(scenario_mod.load(scenario), hand, seed, start, window, rate)
    method_config = PaperTransferConfig() if method == "paper" else SkillTransferConfig()
    engine = transfer_mod.make_transfer(model, mentors.load(mentor, window), method_config)
    trial.check_outputs(record, json_path)
    with terminal.progress("simulating the trainee", "samples", trainee.config.n_samples) as update:
        before = trainee.simulate(lambda done, _: update(done))
    figures = transfer_mod.evaluate(engine, before)
    windows = {"N": before, "C": figures.pop("enhanced"), "lowpass": figures.pop("lowpassed")}
    title = f"skill transfer · {method} · {scenario} · {hand} hand · mentor {mentor}"
    terminal.print_transfer(figures, title, terminal.console_for(json_path))
    resolved = {
        "session": config_dict(trainee.config),
        "method": method,
        "transfer": to_dict(method_config),
        "mentor": mentor,
        "window_start_s": start,
        "weights": str(weights or "default"),
    }
    result = {**figures, "method": method, "mentor": mentor}
    with interrupts.held():
        trial.write_windows(windows, rate, record, json_path, result, resolved)


@cli.command()
@option("--out", type=PATH, required=True, help="Output folder.")
@option("--windows", type=click.IntRange(2, 200), default=30)
@option("--users", type=click.IntRange(1, 50), default=5)
@option("--trials", type=click.IntRange(1, 50), default=6)
@option("--seeds", type=click.IntRange(1, 100), default=10)
@workers_option
@seed_option
@weights_option
def reproduce(out: Path, weights: Path | None, **sizes: int) -> None:
    """Regenerate the paper's figures and claims in simulation, for the paper's method and the
    product's: OUT/report.md, OUT/results.json and PNG figures."""
    from skillsim import report

    model, _ = load_checkpoint(weights)
    config = report.ReproduceConfig(**sizes, weights=str(weights or ""))
    check_folder(out)
    results = report.reproduce(model, config, progress=terminal.stderr.print)
    terminal.stdout.print(report.markdown(results))
    _write_folder(out, lambda folder: report.write(results, folder))


@cli.command(name="compare")
@option(
    "--policies",
    default="none,paper,skill,damping,canceller,fixture",
    callback=_names,
    help="Comma-separated policy names (as --guidance of `skillsim run` takes them).",
)
@option("--hands", default="left,right", callback=_names, help="Comma-separated hands.")
@option("--seeds", type=click.IntRange(1, 1000), default=10)
@option("--first-seed", type=click.IntRange(min=0), default=0)
@scenario_option
@duration_option("Simulated seconds per run [default: the scenario's].")
@option("--out", type=PATH, help="Folder for the CSV, table, figure.")
@workers_option
@mentor_option
def compare_command(
    policies: tuple[str, ...],
    hands: tuple[str, ...],
    seeds: int,
    first_seed: int,
    scenario: str,
    duration: float | None,
    out: Path | None,
    workers: int,
    mentor: str,
) -> None:
    """Run every policy x hand x seed (paired: the same seeds for every policy) and print
    mean ± std of tracking and path RMSE, tremor and noise energy, ApEn, SkillNet's expert
    probability and mean/peak force; --out writes results.csv, summary.md and compare.png."""
    from skillsim import compare

    config = compare.CompareConfig(
        policies=policies,
        hands=hands,
        seeds=seeds,
        first_seed=first_seed,
        scenario=scenario,
        duration_s=duration,
        workers=workers,
        guidance=GuidanceConfig(mentor=mentor),
    )
    if out is not None:
        check_folder(out)
    with terminal.progress("comparing", "runs", len(policies) * len(hands) * seeds) as update:
        rows = compare.sweep(config, out, progress=lambda done, _: update(done))
    labels = {measure: compare.LABELS[measure] for measure in compare.MEASURES}
    title = f"{scenario} · {{}} hand · {seeds} paired seeds · mean ± std".format
    for table in terminal.compare_tables(compare.table(rows), labels, policies, hands, title):
        terminal.stdout.print(table)
    if out is not None:
        _write_folder(out, lambda folder: compare.write(rows, config, folder))


def main(argv: list[str] | None = None) -> None:
    """Console entry point. Every user error ends with one line and exit code 2; a diverged
    simulation or a failed user policy with exit code 1; Ctrl-C with 130 and SIGTERM with 143
    (what an interrupted command keeps is in its line). ``SKILLSIM_DEBUG=1`` also prints the
    traceback."""
    # MuJoCo's own warnings (printed, and logged to MUJOCO_LOG.TXT in the working folder) are
    # read from mjData.warning by the session instead
    mujoco.set_mju_user_warning(lambda message: None)
    args = sys.argv[1:] if argv is None else list(argv)
    try:
        with interrupts.sigterm_raises(), cli.make_context("skillsim", args) as ctx:
            cli.invoke(ctx)
    except click.exceptions.Exit as exc:
        sys.exit(exc.exit_code)
    except click.ClickException as exc:
        _fail(f"error: {exc.format_message()}", 2, exc)
    except SimulationDiverged as exc:  # a PolicyFailed too
        _fail(f"error: {exc}", 1, exc)
    except SkillsimError as exc:
        _fail(f"error: {exc}", 2, exc)
    except KeyboardInterrupt as exc:  # Ctrl-C, SIGTERM (Terminated), RunInterrupted, ...
        cause = exc.__cause__ if isinstance(exc.__cause__, KeyboardInterrupt) else exc
        if sys.stderr.isatty():
            click.echo(err=True)  # end the terminal's ^C line
        message = f"interrupted by {interrupts.signal_name(cause)}: {str(exc) or 'nothing written'}"
        _fail(message, interrupts.exit_code(cause), exc)


def _fail(message: str, code: int, exc: BaseException) -> None:
    """Print ``skillsim: message`` (after the traceback under SKILLSIM_DEBUG=1) and exit with
    ``code``."""
    if os.environ.get("SKILLSIM_DEBUG", "") not in ("", "0"):
        traceback.print_exception(exc)
    click.echo(f"skillsim: {message}", err=True)
    sys.exit(code)
