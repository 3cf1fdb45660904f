"""The ``skillsim`` command line: parse, call the library, print. Lengths on the command line
and in printed tables are in mm; everything inside is SI.

Bad input ends with a one-line ``skillsim: error: ...`` on stderr and exit code 2.
"""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import click
import mujoco
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn
from rich.table import Table

from skillsim import scenario as scenario_mod
from skillsim.config import ConfigError, HandProfile, SkillsimError, replace
from skillsim.outputs import atomic, check_writable
from skillsim.scenario import MAX_DURATION_S
from skillsim.session import GUIDANCE, SessionConfig, SimulationDiverged, Trace, config_dict
from skillsim.session import run as run_session
from skillsim.session import summary as run_summary
from skillsim.trainee import PROFILES

stderr = Console(stderr=True)
stdout = Console()

#: command-line override -> (HandProfile field, factor from the CLI unit to SI)
HAND_FLAGS: dict[str, tuple[str, float]] = {
    "tremor_amp": ("tremor_amp_m", 1e-3),
    "tremor_hz": ("tremor_hz", 1.0),
    "noise": ("noise_amp_m", 1e-3),
    "delay": ("delay_s", 1.0),
}


def resolve_hand(
    base: HandProfile, flags: dict[str, float | None], params: tuple[str, ...]
) -> HandProfile:
    """``base`` with the command-line hand overrides applied: the unit-converted shortcut
    ``flags`` first, then ``--hand-param KEY=VALUE`` (SI). Errors name the flag."""
    for flag, value in flags.items():
        if value is None:
            continue
        field, factor = HAND_FLAGS[flag]
        try:
            base = replace(base, "hand", **{field: value * factor})
        except ConfigError as exc:
            raise ConfigError(f"--{flag.replace('_', '-')} {value}: {exc}") from None
    for param in params:
        key, sep, text = param.partition("=")
        try:
            value = float(text)
        except ValueError:
            value = None
        if not sep or value is None:
            raise ConfigError(f"--hand-param {param!r}: expected KEY=NUMBER, e.g. jerk_amp_m=5e-4")
        try:
            base = replace(base, "hand", **{key.strip(): value})
        except ConfigError as exc:
            raise ConfigError(f"--hand-param {param!r}: {exc}") from None
    return base


def sidecar(path: Path) -> Path:
    """Where the resolved config of the recording ``path`` is saved: ``NAME.config.json``."""
    return path.with_name(f"{path.stem}.config.json")


def _progress_bar() -> Progress:
    return Progress(
        TextColumn("[bold]simulating"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total} samples"),
        TimeRemainingColumn(),
        console=stderr,
        transient=True,
    )


def _print_summary(figures: dict[str, Any]) -> None:
    table = Table(title=f"{figures['scenario']} · {figures['hand']} hand · {figures['guidance']}")
    table.add_column("measure")
    table.add_column("value", justify="right")
    rows = [
        ("tracking RMSE", f"{figures['tracking_rmse_mm']:.3f} mm"),
        ("tremor energy (8-12 Hz RMS)", f"{figures['tremor_energy']:.4f} mm"),
        ("noise energy (>=13 Hz RMS)", f"{figures['noise_energy']:.4f} mm"),
        ("approximate entropy", f"{figures['apen']:.3f}"),
        ("mean device force", f"{figures['mean_force_n']:.3f} N"),
        ("peak device force", f"{figures['peak_force_n']:.3f} N"),
        ("sim time", f"{figures['sim_seconds']:.1f} s"),
        ("wall time", f"{figures['wall_seconds']:.2f} s"),
        ("real-time factor", f"{figures['realtime_factor']:.0f}x"),
    ]
    for name, value in rows:
        table.add_row(name, value)
    stdout.print(table)


def _spawn_viewer(path: Path) -> None:
    viewer = shutil.which("rerun")
    if viewer is None:
        stderr.print("skillsim: warning: no Rerun viewer found; open the .rrd file later")
        return
    try:
        subprocess.Popen([viewer, str(path)], start_new_session=True)
    except OSError as exc:
        stderr.print(f"skillsim: warning: could not start the Rerun viewer ({exc})")


def _write_outputs(
    trace: Trace, record: Path | None, json_path: Path | None, figures: dict[str, Any]
) -> None:
    resolved = config_dict(trace.config)
    if record is not None:
        from skillsim import viz  # rerun is imported only when a recording is asked for

        viz.record(trace, record, resolved)
        with atomic(sidecar(record)) as tmp:
            tmp.write_text(json.dumps(resolved, indent=2) + "\n")
    if json_path is not None:
        with atomic(json_path) as tmp:
            tmp.write_text(json.dumps({**figures, "config": resolved}, indent=2) + "\n")


def _check_duration(
    ctx: click.Context, param: click.Parameter, value: float | None
) -> float | None:
    if value is not None and not (math.isfinite(value) and 1.0 <= value <= MAX_DURATION_S):
        raise click.BadParameter(f"expected 1 to {MAX_DURATION_S:g} s, got {value!r}")
    return value


def _check_outputs(record: Path | None, json_path: Path | None) -> None:
    """Fail before any work if an output cannot be written or two outputs share a file."""
    named = {"--record": record, "--json": json_path}
    if record is not None:
        named["--record (its config)"] = sidecar(record)
    paths = {k: p.resolve() for k, p in named.items() if p is not None}
    for option, path in paths.items():
        clash = [other for other, p in paths.items() if p == path and other != option]
        if clash:
            raise SkillsimError(f"{option} {named[option]}: the same file as {clash[0]}")
    if record is not None:
        check_writable(record, "--record")
        check_writable(sidecar(record), "--record")
    if json_path is not None:
        check_writable(json_path, "--json")


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="skillsim")
def cli() -> None:
    """Simulated mentor-trainee haptic training on a Phantom Premium (MuJoCo)."""


@cli.command()
@click.option(
    "--scenario", default="squiggly", show_default=True, help="Built-in name or .toml path."
)
@click.option("--hand", type=click.Choice(sorted(PROFILES)), default="right", show_default=True)
@click.option("--guidance", type=click.Choice(sorted(GUIDANCE)), default="none", show_default=True)
@click.option(
    "--duration",
    type=float,
    callback=_check_duration,
    help=f"Simulated seconds, 1 to {MAX_DURATION_S:g} [default: the scenario's].",
)
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True)
@click.option("--record", type=click.Path(path_type=Path), help="Write a Rerun recording (.rrd).")
@click.option(
    "--json", "json_path", type=click.Path(path_type=Path), help="Write the figures as JSON."
)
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
    """
    _check_outputs(record, json_path)
    task = scenario_mod.load(scenario)
    profile = resolve_hand(task.hand(PROFILES[hand]), hand_flags, hand_params)
    config = SessionConfig(
        scenario=task,
        hand_name=hand,
        hand=profile,
        guidance=guidance,
        seed=seed,
        duration_s=duration,
    )
    if spawn and record is None:
        record = Path(tempfile.mkdtemp(prefix="skillsim-")) / "run.rrd"
    with _progress_bar() as bar:
        job = bar.add_task("run", total=config.n_samples)
        try:
            trace = run_session(config, progress=lambda done, _: bar.update(job, completed=done))
        except SimulationDiverged as exc:
            _write_outputs(exc.trace, record, None, {})
            raise
    figures = run_summary(trace)
    _write_outputs(trace, record, json_path, figures)
    _print_summary(figures)
    if record is not None:
        stderr.print(f"recording: {record}")
        if spawn:
            _spawn_viewer(record)


def main(argv: list[str] | None = None) -> None:
    """Console entry point: maps every user error to one line and exit code 2 (a diverged
    simulation: exit code 1)."""
    # MuJoCo's own warnings (printed, and logged to MUJOCO_LOG.TXT in the working folder) are
    # read from mjData.warning by the session instead
    mujoco.set_mju_user_warning(lambda message: None)
    try:
        cli.main(args=argv, prog_name="skillsim", standalone_mode=False)
    except click.exceptions.Exit as exc:
        sys.exit(exc.exit_code)
    except click.Abort:
        stderr.print("skillsim: aborted")
        sys.exit(130)
    except click.ClickException as exc:
        click.echo(f"skillsim: error: {exc.format_message()}", err=True)
        sys.exit(2)
    except SimulationDiverged as exc:
        click.echo(f"skillsim: error: {exc}", err=True)
        sys.exit(1)
    except SkillsimError as exc:
        click.echo(f"skillsim: error: {exc}", err=True)
        sys.exit(2)
    except KeyboardInterrupt:
        stderr.print("skillsim: interrupted; no output written")
        sys.exit(130)
