"""What the command line shows: progress, the tables of figures (mm at this edge) and the
Rerun viewer. The library never prints; the CLI passes :func:`progress` in where work is long.
"""

from __future__ import annotations

import contextlib
import math
import shutil
import subprocess
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import click
from rich import box
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn
from rich.table import Table

from skillsim.outputs import reaches_stdout

stderr = Console(stderr=True)
stdout = Console()

#: ``update(done, status="")`` of a job in progress
Update = Callable[..., None]


def console_for(json_path: Path | None) -> Console:
    """Where tables are printed: standard output, unless the JSON goes there."""
    return stderr if json_path is not None and reaches_stdout(json_path) else stdout


@contextlib.contextmanager
def progress(label: str, unit: str, total: int) -> Iterator[Update]:
    """Yield ``update(done, status="")`` for a job of ``total`` units: a bar on a terminal,
    else a plain line at the first update, at every tenth and at the end (for logs). Nothing
    shows before the first update (the work's start), so an error found before it is the
    only line."""
    if stderr.is_terminal:
        with contextlib.ExitStack() as stack:
            shown: dict[str, Any] = {}

            def advance(done: int, status: str = "") -> None:
                if not shown:
                    bar = stack.enter_context(
                        Progress(
                            TextColumn(f"[bold]{label}"),
                            BarColumn(),
                            TextColumn(f"{{task.completed}}/{{task.total}} {unit}"),
                            TextColumn("{task.fields[status]}"),
                            TimeRemainingColumn(),
                            console=stderr,
                            transient=True,
                        )
                    )
                    shown.update(bar=bar, task=bar.add_task(label, total=total, status=""))
                shown["bar"].update(shown["task"], completed=done, status=status)

            yield advance
        return
    step = max(1, math.ceil(total / 10))
    last: list[int | None] = [None]

    def update(done: int, status: str = "") -> None:
        first, previous = last[0] is None, last[0] or 0
        if first or done >= previous + step or (done == total and previous != total):
            last[0] = done
            click.echo(f"skillsim: {label}: {done}/{total} {unit} {status}".rstrip(), err=True)

    yield update


def print_text(text: str) -> None:
    """Print ``text`` (e.g. markdown) to standard output as it is: no wrapping, no markup."""
    stdout.print(text, soft_wrap=True, markup=False, highlight=False)


def spawn_viewer(path: Path) -> None:
    """Open the Rerun viewer on the recording ``path`` in its own session (``rerun FILE``;
    ``rerun.spawn`` starts a viewer for a live stream and takes no file)."""
    viewer = shutil.which("rerun")
    if viewer is None:
        stderr.print("skillsim: warning: no Rerun viewer found; open the .rrd file later")
        return
    try:
        subprocess.Popen([viewer, str(path)], start_new_session=True)
    except OSError as exc:
        stderr.print(f"skillsim: warning: could not start the Rerun viewer ({exc})")


def run_table(figures: dict[str, Any]) -> Table:
    """The figures of one trial (``skillsim run``)."""
    table = Table(title=f"{figures['scenario']} · {figures['hand']} hand · {figures['guidance']}")
    table.add_column("measure")
    table.add_column("value", justify="right")
    guided = figures.get("mean_novice_prob") is not None
    rows = [
        ("tracking RMSE", f"{figures['tracking_rmse_mm']:.3f} mm"),
        ("tremor energy (8-12 Hz RMS)", f"{figures['tremor_energy']:.4f} mm"),
        ("noise energy (>=13 Hz RMS)", f"{figures['noise_energy']:.4f} mm"),
        ("approximate entropy", "n/a" if figures["apen"] is None else f"{figures['apen']:.3f}"),
        *_objective_rows(figures),
        ("mean device force", f"{figures['mean_force_n']:.3f} N"),
        ("peak device force", f"{figures['peak_force_n']:.3f} N"),
        *(
            [
                ("samples guided (skill transfer on)", f"{100 * figures['guided_fraction']:.0f} %"),
                (
                    "P(expert) judged while guiding (gain 1 - P)",
                    f"{1 - figures['mean_novice_prob']:.3f}",
                ),
                (
                    "enhanced path's largest distance |C - N|",
                    f"{figures['max_deviation_mm']:.3f} mm",
                ),
            ]
            if guided
            else []
        ),
        ("sim time", f"{figures['sim_seconds']:.1f} s"),
        ("wall time", f"{figures['wall_seconds']:.2f} s"),
        ("real-time factor", f"{figures['realtime_factor']:.0f}x"),
    ]
    for name, value in rows:
        table.add_row(name, value)
    return table


def _objective_rows(figures: dict[str, Any]) -> list[tuple[str, str]]:
    """The run table's rows of the SkillNet scores and objective measures it has."""
    rows = []
    for key, label, fmt in (
        ("expert_prob", "SkillNet P(expert)", "{:.3f}"),
        ("expert_logit", "SkillNet log-odds (expert)", "{:+.2f}"),
        ("skill_score", "skill score (0 novice, 1 expert)", "{:.3f}"),
        ("economy_of_motion", "economy of motion (tip / target path)", "{:.3f}"),
        ("sparc", "SPARC (per lap)", "{:.3f}"),
        ("lag_ms", "along-track lag", "{:.0f} ms"),
        ("task_time_s", "task time", "{:.1f} s"),
    ):
        if figures.get(key) is not None:
            rows.append((label, fmt.format(figures[key])))
    return rows


def rows_table(title: str, rows: list[tuple[str, str]]) -> Table:
    """A two-column table of (measure, value) ``rows``."""
    table = Table(title=title)
    table.add_column("measure")
    table.add_column("value", justify="right")
    for name, value in rows:
        table.add_row(name, value)
    return table


def accuracy_table(rows: list[tuple[str, dict[str, Any]]], reference: bool) -> Table:
    """SkillNet's held-out accuracies (``skillsim train``), with the reference classifier's."""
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
    return table


def assessment_table(result: dict[str, Any], source: str) -> Table:
    """The expert probability (and its log-odds) of every window and overall (``skillsim
    assess``)."""
    table = Table(title=f"SkillNet assessment · {source}")
    for column in ("window", "from (s)", "to (s)", "expert probability", "log-odds"):
        table.add_column(column, justify="right")
    for k, row in enumerate(result["windows"]):
        table.add_row(
            str(k + 1),
            f"{row['start_s']:.1f}",
            f"{row['end_s']:.1f}",
            f"{row['expert_prob']:.3f}",
            f"{row['expert_logit']:+.2f}",
        )
    table.add_row(
        "overall", "", "", f"{result['expert_prob']:.3f}", f"{result['expert_logit']:+.2f}"
    )
    return table


def print_transfer(figures: dict[str, Any], title: str, console: Console) -> None:
    """The measures of N, C and the low-pass of N, and the transfer's line (``transfer``)."""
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


def compare_tables(
    summary: dict[tuple[str, str], dict[str, Any]],
    labels: dict[str, str],
    policies: tuple[str, ...],
    hands: tuple[str, ...],
    title: Callable[[str], str],
) -> list[Table]:
    """One table per hand, titled ``title(hand)``, of mean ± std per policy (``skillsim
    compare``); ``summary`` maps (policy, hand) to its runs, diverged runs and (mean, std) of
    every measure in ``labels``. A policy without figures for a hand (its runs failed) has
    no column there, and a hand without any has no table."""
    from skillsim.stats import mean_std_text  # scipy: only once a comparison has run

    tables = []
    for hand in hands:
        shown = [policy for policy in policies if (policy, hand) in summary]
        if not shown:
            continue
        table = Table(box=box.SIMPLE_HEAD, title=title(hand))
        table.add_column("measure")
        for policy in shown:
            table.add_column(policy, justify="right")
        entries = [summary[(policy, hand)] for policy in shown]
        table.add_row("diverged runs", *(f"{e['diverged']}/{e['runs']}" for e in entries))
        for measure, label in labels.items():
            cells = (mean_std_text(*e[measure], (3, 2), "\n±", "") for e in entries)
            table.add_row(label, *cells)
        tables.append(table)
    return tables
