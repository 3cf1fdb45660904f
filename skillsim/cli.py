"""The ``skillsim`` command line: parse, call the library, print. Lengths on the command line
and in printed tables are in mm; everything inside is SI.

Bad input ends with a one-line ``skillsim: error: ...`` on stderr and exit code 2.
"""

from __future__ import annotations

import contextlib
import math
import os
import shutil
import subprocess
import sys
import tempfile
import traceback
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import click
import mujoco
from rich import box
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn
from rich.table import Table

from skillsim import interrupts, trial
from skillsim import scenario as scenario_mod
from skillsim.config import (
    GuidanceConfig,
    PaperTransferConfig,
    SkillsimError,
    SkillTransferConfig,
    to_dict,
)
from skillsim.guidance import guidance_overrides
from skillsim.jobs import SweepInterrupted
from skillsim.outputs import (
    check_folder,
    check_outputs,
    reaches_stdout,
    write_folder,
    write_json,
)
from skillsim.policy import GUIDANCE
from skillsim.scenario import MAX_DURATION_S, check_duration
from skillsim.session import (
    Session,
    SessionConfig,
    SimulationDiverged,
    config_dict,
    trial_config,
)
from skillsim.session import run as run_session
from skillsim.skillnet.model import SkillNetConfig
from skillsim.trainee import PROFILES, hand_overrides
from skillsim.trial import sidecar

#: options shared by several commands
weights_option = click.option(
    "--weights", type=click.Path(path_type=Path), help="A SkillNet checkpoint."
)
mentor_option = click.option(
    "--mentor",
    default=GuidanceConfig.mentor,
    show_default=True,
    help="A library mentor (TASK-expert or TASK-right, TASK a built-in scenario) or a "
    ".csv/.npy file of positions (m, 30 Hz) whose first 20 s are the window.",
)


def json_option(what: str):
    """``--json PATH`` (``-``: standard output); ``what`` starts its help."""
    return click.option(
        "--json",
        "json_path",
        type=click.Path(path_type=Path, allow_dash=True),
        help=f"{what} ('-': standard output).",
    )


seed_option = click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True)

stderr = Console(stderr=True)
stdout = Console()


def _print_summary(figures: dict[str, Any], console: Console) -> None:
    table = Table(title=f"{figures['scenario']} · {figures['hand']} hand · {figures['guidance']}")
    table.add_column("measure")
    table.add_column("value", justify="right")
    rows = [
        ("tracking RMSE", f"{figures['tracking_rmse_mm']:.3f} mm"),
        ("tremor energy (8-12 Hz RMS)", f"{figures['tremor_energy']:.4f} mm"),
        ("noise energy (>=13 Hz RMS)", f"{figures['noise_energy']:.4f} mm"),
        ("approximate entropy", "n/a" if figures["apen"] is None else f"{figures['apen']:.3f}"),
        ("mean device force", f"{figures['mean_force_n']:.3f} N"),
        ("peak device force", f"{figures['peak_force_n']:.3f} N"),
        *(
            [
                ("guided samples", f"{100 * figures['guided_fraction']:.0f} %"),
                ("mean novice probability (eps)", f"{figures['mean_novice_prob']:.3f}"),
                ("max deviation |C - N|", f"{figures['max_deviation_mm']:.3f} mm"),
            ]
            if figures.get("mean_novice_prob") is not None
            else []
        ),
        ("sim time", f"{figures['sim_seconds']:.1f} s"),
        ("wall time", f"{figures['wall_seconds']:.2f} s"),
        ("real-time factor", f"{figures['realtime_factor']:.0f}x"),
    ]
    for name, value in rows:
        table.add_row(name, value)
    console.print(table)


def _spawn_viewer(path: Path) -> None:
    viewer = shutil.which("rerun")
    if viewer is None:
        stderr.print("skillsim: warning: no Rerun viewer found; open the .rrd file later")
        return
    try:
        subprocess.Popen([viewer, str(path)], start_new_session=True)
    except OSError as exc:
        stderr.print(f"skillsim: warning: could not start the Rerun viewer ({exc})")


def _console(json_path: Path | None) -> Console:
    """Where tables are printed: standard output, unless the JSON goes there."""
    return stderr if json_path is not None and reaches_stdout(json_path) else stdout


def _check_duration(
    ctx: click.Context, param: click.Parameter, value: float | None
) -> float | None:
    return value if value is None else check_duration(value, "--duration")


def _check_outputs(record: Path | None, json_path: Path | None) -> None:
    """Fail before any work if an output cannot be written or two outputs share a file."""
    check_outputs(
        {
            "--record": record,
            "--record (its config)": None if record is None else sidecar(record),
            "--json": json_path,
        },
        allow_stdout=("--json",),
    )


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="skillsim")
def cli() -> None:
    """Simulated mentor-trainee haptic training on a Phantom Premium (MuJoCo)."""


@cli.command()
@click.option(
    "--scenario", default="squiggly", show_default=True, help="Built-in name or .toml path."
)
@click.option("--hand", type=click.Choice(sorted(PROFILES)), default="right", show_default=True)
@click.option(
    "--guidance",
    default="skill",
    show_default=True,
    help=f"One of {', '.join(GUIDANCE)}; or module:attr (a GuidancePolicy subclass or a "
    "function observation -> force in N); or a Stable-Baselines3 .zip trained on "
    "skillsim/Guidance-v0 (extra 'rl').",
)
@mentor_option
@click.option(
    "--stiffness", type=float, help="K of the paper and fixture springs, N/m (all axes) [100]."
)
@click.option(
    "--damping", type=float, help="B of the skill, damping and canceller policies, N s/m [40]."
)
@weights_option
@click.option(
    "--duration",
    type=float,
    callback=_check_duration,
    help=f"Simulated seconds, 1 to {MAX_DURATION_S:g} [default: the scenario's].",
)
@seed_option
@click.option("--record", type=click.Path(path_type=Path), help="Write a Rerun recording (.rrd).")
@json_option("Write the figures as JSON")
@click.option("--spawn", is_flag=True, help="Open the Rerun viewer on the recording.")
@click.option("--tremor-amp", type=float, help="Tremor RMS at the tip, mm.")
@click.option("--tremor-hz", type=float, help="Tremor centre frequency, Hz.")
@click.option("--noise", type=float, help="High-frequency jitter RMS at the tip, mm.")
@click.option("--delay", type=float, help="Visuomotor delay, s.")
@click.option(
    "--hand-param",
    "hand_params",
    multiple=True,
    metavar="KEY=VALUE",
    help="Set any hand parameter in SI units (a field of skillsim.config.HandProfile); repeatable.",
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
    """Simulate one trial and print its figures.

    With --record, the resolved config is also saved beside the recording as NAME.config.json.
    A diverged or interrupted run (Ctrl-C, SIGTERM) writes the recording and the JSON of the
    samples before it, marked "diverged" or "interrupted".
    """
    task = scenario_mod.load(scenario)
    profile = hand_overrides(task.hand(PROFILES[hand]), hand_flags, hand_params)
    config = SessionConfig(
        scenario=task,
        hand_name=hand,
        hand=profile,
        guidance=guidance,
        guidance_config=guidance_overrides(mentor, stiffness, damping, weights),
        seed=seed,
        duration_s=duration,
    )
    session = Session(config)  # builds the policy: its weights, mentor, user code
    if spawn and record is None:
        record = Path(tempfile.mkdtemp(prefix="skillsim-")) / "run.rrd"
    _check_outputs(record, json_path)
    with _progress("simulating", "samples", config.n_samples) as update:
        outcome = trial.run(session, progress=lambda done, _: update(done))
    with interrupts.held():
        written = trial.write(outcome, record, json_path)
    outcome.raise_stop(written)
    _print_summary(outcome.figures, _console(json_path))
    if record is not None:
        stderr.print(f"recording: {record}")
        if spawn:
            _spawn_viewer(record)


@contextlib.contextmanager
def _progress(label: str, unit: str, total: int) -> Iterator[Callable[..., None]]:
    """Yield ``update(done, status="")`` for a job of ``total`` units: a bar on a terminal,
    else a plain line at the start, at every tenth and at the end (for logs)."""
    if stderr.is_terminal:
        with Progress(
            TextColumn(f"[bold]{label}"),
            BarColumn(),
            TextColumn(f"{{task.completed}}/{{task.total}} {unit}"),
            TextColumn("{task.fields[status]}"),
            TimeRemainingColumn(),
            console=stderr,
            transient=True,
        ) as bar:
            job = bar.add_task(label, total=total, status="")
            yield lambda done, status="": bar.update(job, completed=done, status=status)
        return
    step = max(1, math.ceil(total / 10))
    shown = [0]

    def update(done: int, status: str = "") -> None:
        if done >= shown[0] + step or (done == total and shown[0] != total):
            shown[0] = done
            click.echo(f"skillsim: {label}: {done}/{total} {unit} {status}".rstrip(), err=True)

    click.echo(f"skillsim: {label}: 0/{total} {unit}", err=True)
    yield update


@cli.command()
@click.option(
    "--data",
    "data_spec",
    default="synthetic",
    show_default=True,
    help="'synthetic' or 'jigsaws:PATH' (a JIGSAWS task folder or their parent).",
)
@click.option(
    "--split",
    type=click.Choice(["louo", "loso"]),
    default="louo",
    show_default=True,
    help="JIGSAWS evaluation: Leave One User Out or Leave One SuperTrial Out.",
)
@click.option(
    "--out",
    type=click.Path(path_type=Path),
    default=Path("skillnet-run"),
    show_default=True,
    help="Folder for skillnet.safetensors and skillnet.json.",
)
@seed_option
@click.option(
    "--epochs", type=click.IntRange(min=1, max=1000), help="Maximum epochs [default: 40]."
)
@click.option(
    "--subjects",
    type=click.IntRange(min=4, max=2000),
    default=150,
    show_default=True,
    help="Synthetic training subjects per class.",
)
@click.option(
    "--test-subjects",
    type=click.IntRange(min=1, max=2000),
    default=100,
    show_default=True,
    help="Held-out synthetic subjects per class (seeds never used in training).",
)
@click.option(
    "--workers",
    type=click.IntRange(min=1, max=64),
    default=2,
    show_default=True,
    help="Processes simulating the synthetic cohort.",
)
@click.option(
    "--columns",
    default="20,21,22",
    show_default=True,
    help="JIGSAWS: the one-based x,y,z columns (default: the master right tool tip).",
)
@click.option("--report", is_flag=True, help="Print the reference classifier beside SkillNet.")
@click.option("--no-cache", is_flag=True, help="Regenerate the synthetic cohort.")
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

    def fit(train_trials: list, val_trials: list, label: str, disjoint_by: str):
        with _progress(f"training {label}", "epochs", config.epochs) as update:
            return training.train(
                train_trials,
                val_trials,
                config=config,
                progress=lambda epoch, _, f: update(
                    epoch, f"val loss {f['val_loss']:.3f} acc {f['val_accuracy']:.3f}"
                ),
                disjoint_by=disjoint_by,
            )

    if data_spec == "synthetic":
        sets = {}
        for name, cohort_config in cohort.synthetic_splits(seed, subjects, test_subjects).items():
            total = cohort.n_trials(cohort_config)
            with _progress(f"simulating {name} cohort", "trials", total) as update:
                trials = cohort.generate(
                    cohort_config, workers, lambda done, _: update(done), not no_cache
                )
            sets[name] = (to_dict(cohort_config), trials)
        run = training.train_held_out(sets, config, fit)
    elif data_spec.startswith("jigsaws:"):
        xyz = parse_columns(columns)
        trials = read_jigsaws(Path(data_spec.removeprefix("jigsaws:")), xyz)
        run = training.train_folds(trials, split, data_spec, config, fit)
    else:
        raise SkillsimError(f"--data {data_spec!r}: expected 'synthetic' or 'jigsaws:PATH'")
    meta = run.meta(config, "skillsim " + " ".join(sys.argv[1:]))
    with interrupts.held():
        weights, info = write_folder(
            out, lambda folder: list(save_checkpoint(run.model, folder / "skillnet", meta))
        )
    _print_accuracies(run.rows, report)
    stderr.print(f"checkpoint: {weights} (+ {info.name}); best epoch {run.history.best_epoch}")


def _print_accuracies(rows: list[tuple[str, dict[str, Any]]], reference: bool) -> None:
    table = Table(title="SkillNet held-out accuracy")
    for column in ("evaluation", "classifier", "window acc.", "subject acc.", "windows"):
        table.add_column(column)
    for name, result in rows:
        for classifier in ("skillnet", "reference") if reference else ("skillnet",):
            r = result[classifier]
            table.add_row(
                name,
                classifier,
                f"{r['window_accuracy']:.3f}",
                f"{r['subject_accuracy']:.3f}",
                str(r.get("windows", "")),
            )
    stdout.print(table)


def _load_weights(path: Path | None):
    from skillsim.skillnet.checkpoint import DEFAULT_WEIGHTS, load_checkpoint

    return load_checkpoint(path if path is not None else DEFAULT_WEIGHTS)


@cli.command()
@click.argument("file", required=False, type=click.Path(path_type=Path))
@click.option("--scenario", help="Simulate this scenario [default: squiggly].")
@click.option("--hand", type=click.Choice(sorted(PROFILES)), default="right", show_default=True)
@seed_option
@click.option(
    "--duration",
    type=float,
    callback=_check_duration,
    help="Simulated seconds [default: the scenario's].",
)
@weights_option
@click.option(
    "--stride",
    type=click.IntRange(min=1),
    default=SkillNetConfig.window,
    show_default=True,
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
    model, _ = _load_weights(weights)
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
    table = Table(title=f"SkillNet assessment · {source}")
    for column in ("window", "from (s)", "to (s)", "expert probability"):
        table.add_column(column, justify="right")
    for k, row in enumerate(result["windows"]):
        table.add_row(
            str(k + 1), f"{row['start_s']:.1f}", f"{row['end_s']:.1f}", f"{row['expert_prob']:.3f}"
        )
    table.add_row("overall", "", "", f"{result['expert_prob']:.3f}")
    _console(json_path).print(table)
    if json_path is not None:
        write_json(json_path, {**result, "source": source, "weights": str(weights or "default")})


@cli.command()
@click.option("--scenario", default="squiggly", show_default=True, help="Built-in name or path.")
@click.option("--hand", type=click.Choice(sorted(PROFILES)), default="left", show_default=True)
@click.option("--method", type=click.Choice(["paper", "skill"]), default="skill", show_default=True)
@mentor_option
@seed_option
@click.option(
    "--start",
    type=click.FloatRange(min=0),
    default=20.0,
    show_default=True,
    help="Start of the trainee's 20 s window in the simulated trial, s.",
)
@weights_option
@click.option("--record", type=click.Path(path_type=Path), help="Write N, C, low-pass as .rrd.")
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

    model, _ = _load_weights(weights)
    window, rate = model.config.window, model.config.rate_hz
    config = transfer_mod.trainee_config(
        scenario_mod.load(scenario), hand, seed, start, window, rate
    )
    method_config = PaperTransferConfig() if method == "paper" else SkillTransferConfig()
    engine = transfer_mod.make_transfer(model, mentors.load(mentor, window), method_config)
    _check_outputs(record, json_path)
    with _progress("simulating the trainee", "samples", config.n_samples) as update:
        trace = run_session(config, progress=lambda done, _: update(done))
    first = round(start * rate)
    trainee = trace.measured[first : first + window]
    figures = transfer_mod.evaluate(engine, trainee)
    windows = {"N": trainee, "C": figures.pop("enhanced"), "lowpass": figures.pop("lowpassed")}
    title = f"skill transfer · {method} · {scenario} · {hand} hand · mentor {mentor}"
    _print_transfer(figures, title, _console(json_path))
    resolved = {
        "session": config_dict(config),
        "method": method,
        "transfer": to_dict(method_config),
        "mentor": mentor,
        "window_start_s": start,
        "weights": str(weights or "default"),
    }
    with interrupts.held():
        if record is not None:
            from skillsim import viz

            viz.record_windows(windows, rate, record, resolved)
            write_json(sidecar(record), resolved)
        if json_path is not None:
            result = {**figures, "method": method, "mentor": mentor, "config": resolved}
            write_json(json_path, result)


def _print_transfer(figures: dict[str, Any], title: str, console: Console) -> None:
    table = Table(title=title)
    for column in ("measure", "N (trainee)", "C (enhanced)", "low-pass of N"):
        table.add_column(column, justify="right")
    for key, label, fmt in (
        ("expert_prob", "expert probability", "{:.3f}"),
        ("apen", "approximate entropy", "{:.3f}"),
        ("tremor_mm", "tremor energy (mm)", "{:.4f}"),
        ("noise_mm", "noise energy (mm)", "{:.4f}"),
        ("sparc", "SPARC", "{:.3f}"),
        ("ldlj", "LDLJ", "{:.2f}"),
    ):
        row = (fmt.format(figures["windows"][w][key]) for w in ("N", "C", "lowpass"))
        table.add_row(label, *row)
    console.print(table)
    console.print(
        f"skill enhancement {figures['skill_enhancement_pct']:+.1f} points "
        f"(low-pass {figures['lowpass_enhancement_pct']:+.1f}, cutoff "
        f"{figures['lowpass_cutoff_hz']:.2f} Hz) · max deviation "
        f"{figures['max_deviation_mm']:.3f} mm · {figures['iterations']} iterations, "
        f"stopped: {figures['stop_reason']}"
    )


@cli.command()
@click.option("--out", type=click.Path(path_type=Path), required=True, help="Output folder.")
@click.option("--windows", type=click.IntRange(2, 200), default=30, show_default=True)
@click.option("--users", type=click.IntRange(1, 50), default=5, show_default=True)
@click.option("--trials", type=click.IntRange(1, 50), default=6, show_default=True)
@click.option("--seeds", type=click.IntRange(1, 100), default=10, show_default=True)
@click.option("--workers", type=click.IntRange(1, 64), default=2, show_default=True)
@seed_option
@weights_option
def reproduce(out: Path, weights: Path | None, **sizes: int) -> None:
    """Regenerate the paper's figures and claims in simulation, for the paper's method and the
    product's: OUT/report.md, OUT/results.json and PNG figures."""
    from skillsim import report

    model, _ = _load_weights(weights)
    config = report.ReproduceConfig(**sizes, weights=str(weights or ""))
    check_folder(out)
    results = report.reproduce(model, config, progress=stderr.print)
    with interrupts.held():
        written = write_folder(out, lambda folder: report.write(results, folder))
    stdout.print(report.markdown(results))
    stderr.print(f"written: {', '.join(p.name for p in written)} in {out}")


@cli.command(name="compare")
@click.option(
    "--policies",
    default="none,paper,skill,damping,canceller,fixture",
    show_default=True,
    help="Comma-separated policy names (as --guidance of `skillsim run` takes them).",
)
@click.option("--hands", default="left,right", show_default=True, help="Comma-separated hands.")
@click.option("--seeds", type=click.IntRange(1, 1000), default=10, show_default=True)
@click.option("--first-seed", type=click.IntRange(min=0), default=0, show_default=True)
@click.option("--scenario", default="squiggly", show_default=True, help="Built-in name or path.")
@click.option(
    "--duration",
    type=float,
    callback=_check_duration,
    help="Simulated seconds per run [default: the scenario's].",
)
@click.option("--out", type=click.Path(path_type=Path), help="Folder for the CSV, table, figure.")
@click.option("--workers", type=click.IntRange(1, 64), default=2, show_default=True)
@mentor_option
def compare_command(
    policies: str,
    hands: str,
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
        policies=tuple(p.strip() for p in policies.split(",") if p.strip()),
        hands=tuple(h.strip() for h in hands.split(",") if h.strip()),
        seeds=seeds,
        first_seed=first_seed,
        scenario=scenario,
        duration_s=duration,
        workers=workers,
        guidance=GuidanceConfig(mentor=mentor),
    )
    if out is not None:
        check_folder(out)
    total = len(config.policies) * len(config.hands) * seeds
    try:
        with _progress("comparing", "runs", total) as update:
            rows = compare.run(config, progress=lambda done, _: update(done))
    except SweepInterrupted as exc:
        partial = exc.results
        finished = sum(r["status"] != "not run" for r in partial)
        kept = "nothing written (no --out)"
        if out is not None:
            with interrupts.held():
                write_folder(out, lambda folder: compare.write(partial, config, folder))
            kept = f"{out / 'results.csv'} keeps them, marked incomplete"
        raise KeyboardInterrupt(f"{finished} of {total} runs finished; {kept}") from exc.__cause__
    _print_compare(rows, config)
    if out is not None:
        with interrupts.held():
            written = write_folder(out, lambda folder: compare.write(rows, config, folder))
        stderr.print(f"written: {', '.join(p.name for p in written)} in {out}")


def _print_compare(rows: list[dict[str, Any]], config: Any) -> None:
    from skillsim import compare

    summary = compare.table(rows)
    for hand in config.hands:
        table = Table(
            box=box.SIMPLE_HEAD,
            title=f"{config.scenario} · {hand} hand · {config.seeds} paired seeds · mean ± std",
        )
        table.add_column("measure")
        for policy in config.policies:
            table.add_column(policy, justify="right")
        entries = [summary[(policy, hand)] for policy in config.policies]
        table.add_row("diverged runs", *(f"{e['diverged']}/{e['runs']}" for e in entries))
        for measure in compare.MEASURES:
            table.add_row(
                compare.LABELS[measure],
                *(f"{e[measure][0]:.3g}\n±{e[measure][1]:.2g}" for e in entries),
            )
        stdout.print(table)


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
