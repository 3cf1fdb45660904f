"""Every PNG figure skillsim makes, in one place: `skillsim compare`'s policy comparison,
`skillsim reproduce`'s and `skillsim course`'s figures. matplotlib runs headless (Agg) and is
imported only here."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from skillsim import stats
from skillsim.outputs import writing

DPI = 110


def pyplot():
    """matplotlib's pyplot on the headless Agg backend (imported only when figures are made)."""
    os.environ.setdefault("MPLBACKEND", "Agg")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path, rect: tuple[float, float, float, float] = (0, 0, 1, 1)) -> Path:
    """Lay out (within ``rect`` of the figure), write and close ``fig``."""
    plt = pyplot()
    fig.tight_layout(rect=rect)
    with writing(path) as target:
        fig.savefig(target, dpi=DPI)
    plt.close(fig)
    return path


# --- skillsim compare ------------------------------------------------------------------------


def compare_figure(
    summary: dict[tuple[str, str], dict[str, Any]],
    measures: dict[str, str],
    path: Path,
) -> Path:
    """Bars of mean ± std per (policy, hand) for each of ``measures`` (key -> label): one panel
    per measure, grouped by hand, one colour per policy with a legend."""
    plt = pyplot()
    policies = list(dict.fromkeys(p for p, _ in summary))
    hands = list(dict.fromkeys(h for _, h in summary))
    colours = plt.get_cmap("tab10")
    fig, axes = plt.subplots(1, len(measures), figsize=(3.4 * len(measures), 3.6), squeeze=False)
    width = 0.8 / len(policies)
    for ax, (measure, label) in zip(axes[0], measures.items(), strict=True):
        for j, policy in enumerate(policies):
            entries = [summary.get((policy, hand)) for hand in hands]
            means = [np.nan if e is None else e[measure][0] for e in entries]
            stds = [0.0 if e is None else np.nan_to_num(e[measure][1]) for e in entries]
            x = np.arange(len(hands)) + (j - (len(policies) - 1) / 2) * width
            ax.bar(x, means, width, yerr=stds, capsize=2, color=colours(j % 10), label=policy)
        ax.set_xticks(range(len(hands)), [f"{h} hand" for h in hands])
        ax.set_title(label, fontsize=10)
    handles, names = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, names, loc="lower center", ncol=len(policies), frameon=False)
    return _save(fig, path, rect=(0, 0.1, 1, 1))  # the legend below the panels


# --- skillsim reproduce ----------------------------------------------------------------------


def reproduce_figures(results: dict[str, Any], out: Path) -> list[Path]:
    """The PNG figures of ``skillsim reproduce``'s results in the folder ``out``."""
    paths = [
        transfer_figure(results["transfer"], out / "fig6bc_transfer.png"),
        hands_figure(results["hands"], out / "fig6a_hands.png"),
        mentors_figure(results["mentors"], out / "fig5_mentors.png"),
        closed_loop_figure(results["closed_loop"], out / "closed_loop.png"),
    ]
    if "trajectory" in results:
        paths.append(trajectory_figure(results["trajectory"], out / "fig6_trajectory.png"))
    return paths


def transfer_figure(transfer: list[dict[str, Any]], path: Path) -> Path:
    """Fig. 6 (b, c) analogue: enhancement and deviation per window, tremor and noise of N, C
    and the low-pass of N, per method and window set."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 4, figsize=(16, 4))
    labels = [f"{e['method']}\n{e['windows']}" for e in transfer]
    measures = (
        ("skill_enhancement_pct", "skill enhancement (points)"),
        ("max_deviation_mm", "max deviation (mm)"),
    )
    for ax, (key, title) in zip(axes[:2], measures, strict=True):
        ax.boxplot([[r[key] for r in e["rows"]] for e in transfer])
        ax.set_xticks(range(1, len(labels) + 1), labels, fontsize=7)
        ax.set_title(title)
    axes[1].set_yscale("log")
    bands = (("tremor_mm", "tremor energy (mm)"), ("noise_mm", "noise energy (mm)"))
    for ax, (key, title) in zip(axes[2:], bands, strict=True):
        width = 0.25
        for j, which in enumerate(("N", "C", "lowpass")):
            values = [np.mean([r["windows"][which][key] for r in e["rows"]]) for e in transfer]
            ax.bar(np.arange(len(labels)) + (j - 1) * width, values, width, label=which)
        ax.set_xticks(range(len(labels)), labels, fontsize=7)
        ax.set_yscale("log")
        ax.set_title(title)
        ax.legend(fontsize=7)
    return _save(fig, path)


def hands_figure(hands: dict[str, Any], path: Path) -> Path:
    """Fig. 6 (a) analogue: P(expert) of the right minus the left hand, per user x trial."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 3.5))
    diffs = [p["difference"] for p in hands["pairs"]]
    ax.bar(range(len(diffs)), diffs, color=["tab:green" if d > 0 else "tab:red" for d in diffs])
    ax.axhline(0, color="k", lw=0.8)
    ax.set_xlabel("user x trial")
    ax.set_ylabel("P(expert) right - left")
    ax.set_title("Fig. 6(a): right vs left hand")
    return _save(fig, path)


def mentors_figure(mentors: dict[str, Any], path: Path) -> Path:
    """Fig. 5 analogue: enhancement and deviation per method x mentor x trainee."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.5))
    rows = mentors["table"]
    labels = [f"{r['method']} {r['mentor']} {r['trainee']}" for r in rows]
    for ax, key in zip(axes, ("skill_enhancement_pct", "max_deviation_mm"), strict=True):
        ax.barh(range(len(rows)), [r[key] for r in rows])
        ax.set_yticks(range(len(rows)), labels, fontsize=7)
        ax.set_title(key)
    axes[1].set_xscale("log")
    return _save(fig, path)


def closed_loop_figure(loop: dict[str, Any], path: Path) -> Path:
    """Changes against the unguided trainee per policy setting; diverged settings marked."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(14, 4))
    table = loop["table"]
    names = list(table)
    panels = (
        ("tremor_change_pct", "tremor energy vs unguided (%)"),
        ("rmse_change_pct", "tracking RMSE vs unguided (%)"),
        ("mean_force_n", "mean device force (N)"),
    )
    for ax, (key, title) in zip(axes, panels, strict=True):
        values = [table[n][key] for n in names]
        ax.bar(range(len(names)), [0.0 if v is None else v for v in values])
        for x, (name, v) in enumerate(zip(names, values, strict=True)):
            if v is None:
                ax.annotate(
                    f"diverged {table[name]['diverged']}/{table[name]['runs']}",
                    xy=(x, 0.5),
                    xycoords=("data", "axes fraction"),
                    rotation=90,
                    ha="center",
                    va="center",
                    fontsize=7,
                    color="tab:red",
                )
        ax.axhline(0, color="k", lw=0.8)
        ax.set_xticks(range(len(names)), names, rotation=40, ha="right", fontsize=7)
        ax.set_title(title)
    return _save(fig, path)


def trajectory_figure(trajectory: dict[str, Any], path: Path) -> Path:
    """Fig. 6 analogue: one window of the trainee N, the enhanced C and the low-pass of N
    beside the target path, in the plane of the path (``axes``, two of x, y, z), in mm: the
    whole 20 s window and a close-up of its middle second."""
    plt = pyplot()
    first, second = trajectory["axes"]
    fig, panels = plt.subplots(1, 2, figsize=(11, 5), width_ratios=(1, 2))
    middle, rate = len(trajectory["N"]) // 2, round(trajectory["rate_hz"])
    spans = (slice(None), slice(middle - rate // 2, middle + rate // 2))
    for ax, span in zip(panels, spans, strict=True):
        ax.plot(*(1e3 * trajectory["path"][:, [first, second]].T), color="0.75", lw=4, label="path")
        for name, colour in (("N", "tab:red"), ("lowpass", "tab:orange"), ("C", "tab:blue")):
            window = 1e3 * trajectory[name][span]
            ax.plot(window[:, first], window[:, second], color=colour, lw=1.0, label=name)
        shown = 1e3 * trajectory["N"][span]
        pad = 0.1 * max(np.ptp(shown[:, first]), np.ptp(shown[:, second]))
        ax.set_xlim(shown[:, first].min() - pad, shown[:, first].max() + pad)
        ax.set_ylim(shown[:, second].min() - pad, shown[:, second].max() + pad)
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel(f"{'xyz'[first]} (mm)")
        ax.set_ylabel(f"{'xyz'[second]} (mm)")
    panels[0].set_title(f"{trajectory['label']}: 20 s", fontsize=10)
    panels[1].set_title("its middle second", fontsize=10)
    panels[1].legend(fontsize=8)
    return _save(fig, path)


# --- skillsim course -------------------------------------------------------------------------


def learning_curves(
    rows: list[dict[str, Any]],
    groups: list[str],
    labels: dict[str, str],
    path: Path,
    title: str,
) -> Path:
    """Tracking RMSE, the graded skill score and SkillNet's P(expert) over a course's trials,
    mean ± std over learners
    (the shaded band), one panel row per measure and one colour per group, the groups'
    curves slightly apart so that none hides another; test trials (unguided) are filled
    markers, practice trials open ones."""
    plt = pyplot()
    colours = plt.get_cmap("tab10")
    keys = ("tracking_rmse_mm", "skill_score", "expert_prob")
    fig, axes = plt.subplots(len(keys), 1, figsize=(10.0, 9.0), sharex=True)
    for ax, key in zip(axes, keys, strict=True):
        for j, group in enumerate(groups):
            mine = [r for r in rows if r["group"] == group and r[key] is not None]
            steps = sorted({r["step"] for r in mine})
            if not steps:
                continue
            values = [[r[key] for r in mine if r["step"] == s] for s in steps]
            mean = np.array([np.mean(v) for v in values])
            std = np.array([np.std(v, ddof=1) if len(v) > 1 else 0.0 for v in values])
            x = np.array(steps) + 0.08 * (j - (len(groups) - 1) / 2)
            colour = colours(j % 10)
            ax.plot(x, mean, color=colour, lw=1.2, label=group)
            ax.fill_between(x, mean - std, mean + std, color=colour, alpha=0.12, lw=0)
            tests = np.array([any(r["test"] for r in mine if r["step"] == s) for s in steps])
            ax.plot(x[tests], mean[tests], "o", color=colour, ms=4, ls="none")
            ax.plot(x[~tests], mean[~tests], "o", mfc="none", color=colour, ms=3, ls="none")
        ax.set_ylabel(labels[key])
    axes[0].set_yscale("log")  # a field's guided error dwarfs the tests'
    ticker = plt.matplotlib.ticker
    axes[0].yaxis.set_major_locator(ticker.LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
    axes[0].yaxis.set_major_formatter(ticker.FormatStrFormatter("%g"))
    axes[0].yaxis.set_minor_formatter(ticker.NullFormatter())
    axes[-1].set_xlabel("trial of the course (filled: test trials, unguided; open: practice)")
    fig.suptitle(f"{title}: learning curves, mean ± std over learners", fontsize=10)
    fig.legend(*axes[0].get_legend_handles_labels(), loc="center right", fontsize=8, frameon=False)
    return _save(fig, path, rect=(0, 0, 0.85, 0.96))


def test_bars(groups: dict[str, dict[str, Any]], path: Path, title: str) -> Path:
    """Tracking RMSE of every test block per group, mean with its 95 % confidence interval
    over learners; the axis starts near the smallest figure, so that the differences the
    study rests on show."""
    plt = pyplot()
    tests = list(
        dict.fromkeys(
            name for entry in groups.values() for name, b in entry["blocks"].items() if b["test"]
        )
    )
    colours = plt.get_cmap("tab10")
    fig, ax = plt.subplots(figsize=(1.6 + 1.4 * max(1, len(groups)), 3.8))
    width = 0.8 / max(1, len(tests))
    lows = []
    for j, test in enumerate(tests):
        means, errors = [], [[], []]
        for entry in groups.values():
            described = entry["blocks"].get(test, {}).get("tracking_rmse_mm")
            mean = described["mean"] if described else None
            ci = described["ci"] if described else None
            means.append(np.nan if mean is None else mean)
            errors[0].append(0.0 if ci is None else mean - ci[0])
            errors[1].append(0.0 if ci is None else ci[1] - mean)
            if ci is not None:
                lows.append(ci[0])
        x = np.arange(len(groups)) + (j - (len(tests) - 1) / 2) * width
        label = test.replace("_", " ")
        ax.bar(x, means, width, yerr=errors, capsize=2, color=colours(j % 10), label=label)
    if lows:
        ax.set_ylim(bottom=max(0.0, 0.9 * min(lows)))
    ax.set_xticks(range(len(groups)), list(groups), rotation=15)
    ax.set_ylabel("tracking RMSE (mm), unguided")
    ax.set_title(f"{title}: tests, mean and 95 % CI over learners", fontsize=9)
    ax.legend(
        fontsize=8,
        ncol=min(len(tests), 6),
        frameon=False,
        loc="upper center",
        bbox_to_anchor=(0.5, -0.18),
    )
    return _save(fig, path)


def validation_curve(
    rows: list[dict[str, Any]],
    blocks: list[str],
    curves: list[tuple[str, str]],
    path: Path,
    title: str,
) -> Path:
    """A validation experiment's measures over its trials: one panel per (key, label) of
    ``curves``, mean and 95 % confidence band over learners, one colour per group; the
    blocks (``blocks``, in order) start at the dotted lines."""
    plt = pyplot()
    colours = plt.get_cmap("tab10")
    groups = list(dict.fromkeys(r["group"] for r in rows))
    fig, axes = plt.subplots(len(curves), 1, figsize=(9.0, 2.6 * len(curves) + 0.6), sharex=True)
    axes = np.atleast_1d(axes)
    for ax, (key, label) in zip(axes, curves, strict=True):
        for j, group in enumerate(groups):
            mine = [r for r in rows if r["group"] == group and r[key] is not None]
            steps = sorted({r["step"] for r in mine})
            cells = [stats.describe([r[key] for r in mine if r["step"] == s]) for s in steps]
            mean = np.array([c["mean"] for c in cells], dtype=float)
            low = np.array([c["ci"][0] if c["ci"] else c["mean"] for c in cells], dtype=float)
            high = np.array([c["ci"][1] if c["ci"] else c["mean"] for c in cells], dtype=float)
            colour = colours(j % 10)
            ax.plot(steps, mean, "o-", color=colour, ms=2.5, lw=1.0, label=group)
            ax.fill_between(steps, low, high, color=colour, alpha=0.15, lw=0)
        ax.axhline(0.0, color="0.6", lw=0.6)
        ax.set_ylabel(label, fontsize=8)
    starts = {}
    for r in rows:
        starts.setdefault(r["block"], r["step"])
    for k, name in enumerate(b for b in blocks if b in starts):
        for ax in axes:
            ax.axvline(starts[name] - 0.5, color="0.5", lw=0.6, ls=":")
        axes[0].annotate(  # on three levels, so that short blocks' names do not overlap
            name,
            (starts[name] - 0.4, 1.01 + 0.07 * (k % 3)),
            xycoords=("data", "axes fraction"),
            va="bottom",
            fontsize=7,
        )
    axes[-1].set_xlabel("trial")
    axes[0].legend(fontsize=7, frameon=False, loc="best")
    fig.suptitle(f"{title}: mean and 95 % CI over learners", fontsize=10)
    return _save(fig, path, rect=(0, 0, 1, 0.92))
