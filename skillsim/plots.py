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


def _count(n: int, noun: str) -> str:
    """``n noun``, plural where n is not 1."""
    return f"{n} {noun}{'' if n == 1 else 's'}"


# --- skillsim compare ------------------------------------------------------------------------


def compare_figure(
    summary: dict[tuple[str, str], dict[str, Any]],
    measures: dict[str, str],
    path: Path,
    title: str,
) -> Path:
    """Bars of the mean per (policy, hand) for each of ``measures`` (key -> label), with ± 1
    standard deviation over the seeds as error bars, clipped to the measure's range (0 up,
    and P(expert) to 1): one panel per measure, grouped by hand, one colour per policy with a
    legend; ``title`` says what was run."""
    plt = pyplot()
    policies = list(dict.fromkeys(p for p, _ in summary))
    hands = list(dict.fromkeys(h for _, h in summary))
    colours = plt.get_cmap("tab10")
    fig, axes = plt.subplots(1, len(measures), figsize=(3.4 * len(measures), 3.9), squeeze=False)
    width = 0.8 / len(policies)
    for ax, (measure, label) in zip(axes[0], measures.items(), strict=True):
        top = RANGES.get(measure, (0.0, np.inf))[1]
        for j, policy in enumerate(policies):
            entries = [summary.get((policy, hand)) for hand in hands]
            means = np.array([np.nan if e is None else e[measure][0] for e in entries])
            stds = np.array([0.0 if e is None else np.nan_to_num(e[measure][1]) for e in entries])
            errors = [np.minimum(stds, means), np.minimum(stds, top - means)]
            x = np.arange(len(hands)) + (j - (len(policies) - 1) / 2) * width
            colour = colours(j % 10)
            ax.bar(x, means, width, yerr=errors, capsize=2, color=colour, label=policy)
        ax.set_xticks(range(len(hands)), [f"{h} hand" for h in hands])
        ax.set_ylabel(label)
        ax.set_ylim(bottom=0.0)
    handles, names = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, names, loc="lower center", ncol=len(policies), frameon=False)
    fig.suptitle(
        f"{title}\nbars: mean over seeds; error bars: ± 1 standard deviation over seeds "
        "(clipped at the measure's range)",
        fontsize=10,
    )
    return _save(fig, path, rect=(0, 0.08, 1, 1))  # the legend below the panels


# --- skillsim reproduce ----------------------------------------------------------------------


def reproduce_figures(results: dict[str, Any], out: Path) -> list[Path]:
    """The PNG figures of ``skillsim reproduce``'s results in the folder ``out``."""
    config = results["config"]
    paths = [
        transfer_figure(results["transfer"], out / "fig6bc_transfer.png", config),
        hands_figure(results["hands"], out / "fig6a_hands.png"),
        mentors_figure(results["mentors"], out / "fig5_mentors.png"),
        closed_loop_figure(results["closed_loop"], out / "closed_loop.png", config),
    ]
    if "trajectory" in results:
        paths.append(trajectory_figure(results["trajectory"], out / "fig6_trajectory.png"))
    return paths


def transfer_figure(transfer: list[dict[str, Any]], path: Path, config: dict[str, Any]) -> Path:
    """Fig. 6 (b, c) analogue: enhancement and deviation per window (box plots), and the mean
    tremor and noise energy of N, C and the low-pass of N, per method and window set."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 4, figsize=(16, 4.4))
    labels = [f"{e['method']}\n{e['windows'].replace('_', ' ')}" for e in transfer]
    measures = (
        ("skill_enhancement_pct", "skill enhancement", "P(expert) of C − of N (points)"),
        ("max_deviation_mm", "max deviation |C − N|", "mm, log scale"),
    )
    for ax, (key, title, unit) in zip(axes[:2], measures, strict=True):
        ax.boxplot([[r[key] for r in e["rows"]] for e in transfer])
        ax.set_xticks(range(1, len(labels) + 1), labels, fontsize=7)
        ax.set_title(title, fontsize=10)
        ax.set_ylabel(unit)
    axes[1].set_yscale("log")
    bands = (("tremor_mm", "tremor energy (8–12 Hz)"), ("noise_mm", "noise energy (≥ 13 Hz)"))
    for ax, (key, title) in zip(axes[2:], bands, strict=True):
        width = 0.25
        for j, which in enumerate(("N", "C", "lowpass")):
            values = [np.mean([r["windows"][which][key] for r in e["rows"]]) for e in transfer]
            name = "low-pass of N" if which == "lowpass" else which
            ax.bar(np.arange(len(labels)) + (j - 1) * width, values, width, label=name)
        ax.set_xticks(range(len(labels)), labels, fontsize=7)
        ax.set_yscale("log")
        ax.set_title(title, fontsize=10)
        ax.set_ylabel("RMS, mm (mean over windows), log scale")
        ax.legend(fontsize=7)
    fig.suptitle(
        "skillsim reproduce · Fig. 6 (b, c): skill transfer of "
        f"{_count(config['windows'], 'window')} of 20 s per method and window set (N: trainee, "
        "C: enhanced)",
        fontsize=10,
    )
    return _save(fig, path)


def hands_figure(hands: dict[str, Any], path: Path) -> Path:
    """Fig. 6 (a) analogue: P(expert) of the right minus the left hand, per user x trial."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 3.6))
    pairs = hands["pairs"]
    diffs = [p["difference"] for p in pairs]
    ax.bar(range(len(diffs)), diffs, color=["tab:green" if d > 0 else "tab:red" for d in diffs])
    ax.axhline(0, color="k", lw=0.8)
    users = sorted({p["user"] for p in pairs})
    starts = [next(k for k, p in enumerate(pairs) if p["user"] == u) for u in users]
    ax.set_xticks(starts, [f"user {u + 1}" for u in users], fontsize=8, ha="left")
    ax.set_xlim(-0.6, len(diffs) - 0.4)
    ax.set_xlabel("user × trial (each user's trials from its tick on)")
    ax.set_ylabel("P(expert): right − left hand")
    ax.set_title(
        f"skillsim reproduce · Fig. 6 (a): right vs left hand, squiggly, "
        f"{_count(len(users), 'user')}; "
        f"right rated more expert in {hands['right_more_expert']} of {hands['total']}",
        fontsize=9,
    )
    return _save(fig, path)


def mentors_figure(mentors: dict[str, Any], path: Path) -> Path:
    """Fig. 5 analogue: enhancement and deviation per method x mentor x trainee, mean over
    the windows of each pair."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharey=True)
    rows = mentors["table"]
    methods = list(dict.fromkeys(r["method"] for r in rows))
    labels = [f"{r['mentor'].replace('squiggly-', '')} mentor → {r['trainee']}" for r in rows]
    colours = ["tab:orange" if r["method"] == methods[0] else "tab:blue" for r in rows]
    panels = (
        ("skill_enhancement_pct", "skill enhancement", "P(expert) of C − of N (points)"),
        ("max_deviation_mm", "max deviation |C − N|", "mm, log scale"),
    )
    for ax, (key, title, unit) in zip(axes, panels, strict=True):
        ax.barh(range(len(rows)), [r[key] for r in rows], color=colours)
        ax.set_title(title, fontsize=10)
        ax.set_xlabel(unit)
    axes[0].axvline(0, color="k", lw=0.8)
    axes[0].set_yticks(range(len(rows)), labels, fontsize=8)
    axes[1].set_xscale("log")
    handles = [plt.Rectangle((0, 0), 1, 1, color=c) for c in ("tab:orange", "tab:blue")]
    fig.legend(handles, [f"`{m}` transfer" for m in methods[:2]], loc="lower center", ncol=2)
    fig.suptitle(
        "skillsim reproduce · Fig. 5: mentors (squiggly expert or right hand) × trainees, "
        f"mean over {_count(mentors['windows'], 'squiggly window')} of 20 s per pair",
        fontsize=10,
    )
    return _save(fig, path, rect=(0, 0.07, 1, 1))


def closed_loop_figure(loop: dict[str, Any], path: Path, config: dict[str, Any]) -> Path:
    """Changes against the unguided trainee per policy setting; diverged settings marked."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.4))
    table = loop["table"]
    names = list(table)
    panels = (
        ("tremor_change_pct", "tremor energy", "change vs unguided (%)"),
        ("rmse_change_pct", "tracking RMSE", "change vs unguided (%)"),
        ("mean_force_n", "mean device force", "N"),
    )
    for ax, (key, title, unit) in zip(axes, panels, strict=True):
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
        ax.set_title(title, fontsize=10)
        ax.set_ylabel(unit)
    fig.suptitle(
        "skillsim reproduce · closed loop: left hand, whole squiggly trials, "
        f"{_count(config['seeds'], 'seed')} per setting (mean over the runs that did not "
        "diverge)",
        fontsize=10,
    )
    return _save(fig, path)


def trajectory_figure(trajectory: dict[str, Any], path: Path) -> Path:
    """Fig. 6 analogue: one window of the trainee N, the enhanced C and the low-pass of N
    beside the target path, in the plane of the path (``axes``, two of x, y, z), in mm: the
    whole 20 s window, a close-up of its middle second, and how far C and the low-pass are
    from N over that second (the differences the close-up is too coarse to show)."""
    plt = pyplot()
    first, second = trajectory["axes"]
    fig, panels = plt.subplots(1, 3, figsize=(12.5, 4.8), width_ratios=(0.55, 1.0, 2.2))
    middle, rate = len(trajectory["N"]) // 2, round(trajectory["rate_hz"])
    spans = (slice(None), slice(middle - rate // 2, middle + rate // 2))
    styles = (("N", "tab:red", 1.6), ("lowpass", "tab:orange", 1.0), ("C", "tab:blue", 1.0))
    names = {"N": "N (trainee)", "lowpass": "low-pass of N", "C": "C (enhanced)"}
    for ax, span in zip(panels[:2], spans, strict=True):
        ax.plot(*(1e3 * trajectory["path"][:, [first, second]].T), color="0.8", lw=4, label="path")
        for name, colour, width in styles:
            window = 1e3 * trajectory[name][span]
            ax.plot(window[:, first], window[:, second], color=colour, lw=width, label=names[name])
        shown = 1e3 * trajectory["N"][span]
        pad = 0.1 * max(np.ptp(shown[:, first]), np.ptp(shown[:, second]))
        ax.set_xlim(shown[:, first].min() - pad, shown[:, first].max() + pad)
        ax.set_ylim(shown[:, second].min() - pad, shown[:, second].max() + pad)
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel(f"{'xyz'[first]} (mm)")
        ax.set_ylabel(f"{'xyz'[second]} (mm)")
    panels[0].set_title("the 20 s window", fontsize=10)
    panels[1].set_title("its middle second", fontsize=10)
    span = spans[1]
    seconds = np.arange(span.stop - span.start) / trajectory["rate_hz"]
    for name, colour, _ in styles[1:]:
        gap = 1e3 * np.linalg.norm(trajectory[name][span] - trajectory["N"][span], axis=1)
        panels[2].plot(seconds, gap, "o-", color=colour, ms=3, lw=1.0, label=names[name])
    panels[2].set_xlabel("time in the middle second (s)")
    panels[2].set_ylabel("distance from N (mm)")
    panels[2].set_ylim(bottom=0.0)
    panels[2].set_title("how far each is from N", fontsize=10)
    panels[2].legend(fontsize=8)
    panels[1].legend(fontsize=8, loc="best")
    fig.suptitle(f"skillsim reproduce · Fig. 6: {trajectory['label']}", fontsize=10)
    return _save(fig, path)


# --- skillsim course -------------------------------------------------------------------------


#: the test blocks' colours by name (Okabe & Ito's palette, told apart also in grey and by
#: the colour-blind): pre-tests grey, post-tests, retention and transfer each their own hue;
#: other test blocks take the rest in turn
TEST_COLOURS = {
    "pre": "#999999",
    "pre_transfer": "#cccccc",
    "post": "#56b4e9",
    "retention": "#d55e00",
    "transfer": "#009e73",
}
OTHER_TEST_COLOURS = ("#cc79a7", "#e69f00", "#0072b2", "#f0e442")
#: (lowest, highest) of a measure, where it has them
RANGES = {"expert_prob": (0.0, 1.0), "skill_score": (0.0, 1.0)}


def _curve(rows: list[dict[str, Any]], group: str, key: str) -> dict[str, np.ndarray] | None:
    """``group``'s ``key`` over the course's steps: mean and std (ddof 1; 0 for one
    learner) over learners, and which steps are tests; None without any."""
    mine = [r for r in rows if r["group"] == group and r[key] is not None]
    steps = sorted({r["step"] for r in mine})
    if not steps:
        return None
    values = [[r[key] for r in mine if r["step"] == s] for s in steps]
    return {
        "step": np.array(steps),
        "mean": np.array([np.mean(v) for v in values]),
        "std": np.array([np.std(v, ddof=1) if len(v) > 1 else 0.0 for v in values]),
        "test": np.array([any(r["test"] for r in mine if r["step"] == s) for s in steps]),
    }


def _blocks(rows: list[dict[str, Any]], group: str) -> list[tuple[str, int, int, bool]]:
    """``group``'s blocks in course order: name, first and last step, whether a test."""
    spans: list[list] = []
    for r in sorted((r for r in rows if r["group"] == group), key=lambda r: r["step"]):
        if spans and spans[-1][0] == r["block"]:
            spans[-1][2] = r["step"]
        else:
            spans.append([r["block"], r["step"], r["step"], bool(r["test"])])
    return [tuple(span) for span in spans]


def _draw_curve(ax, curve: dict[str, np.ndarray], colour, key: str, line: str = "-") -> None:
    """One group's curve on ``ax``: mean line, ± std band (within the measure's range), test
    trials filled and practice trials open."""
    low, high = RANGES.get(key, (-np.inf, np.inf))
    x, mean, std, tests = curve["step"], curve["mean"], curve["std"], curve["test"]
    ax.plot(x, mean, line, color=colour, lw=1.2)
    ax.fill_between(
        x, np.clip(mean - std, low, high), np.clip(mean + std, low, high), color=colour,
        alpha=0.18, lw=0,
    )  # fmt: skip
    ax.plot(x[tests], mean[tests], "o", color=colour, ms=3.5, ls="none")
    ax.plot(x[~tests], mean[~tests], "o", mfc="white", color=colour, ms=2.5, ls="none")


def learning_curves(
    rows: list[dict[str, Any]],
    groups: list[str],
    labels: dict[str, str],
    path: Path,
    title: str,
) -> Path:
    """Tracking RMSE, the graded skill score and SkillNet's P(expert) over a course's
    trials, mean ± std over learners: one row of panels per measure and one column per
    group, so that no group hides another, with the first group (the reference) drawn in
    grey behind the others; test trials (unguided) filled, practice trials open, test blocks
    shaded and every block named above its trials."""
    plt = pyplot()
    palette = [plt.get_cmap("tab10")(k) for k in (0, 1, 2, 3, 4, 5, 6, 8, 9)]  # no grey

    def colour_of(column: int):
        return palette[column % len(palette)]

    keys = ("tracking_rmse_mm", "skill_score", "expert_prob")
    fig, axes = plt.subplots(
        len(keys), len(groups), figsize=(max(6.5, 1.0 + 2.6 * len(groups)), 7.6), sharex=True,
        sharey="row", squeeze=False,
    )  # fmt: skip
    for column, group in enumerate(groups):
        blocks = _blocks(rows, group)
        for row, key in enumerate(keys):
            ax = axes[row][column]
            _mark_blocks(ax, blocks)
            reference = _curve(rows, groups[0], key)
            if column > 0 and reference is not None:
                _draw_curve(ax, reference, "0.6", key, "--")
            curve = _curve(rows, group, key)
            if curve is not None:
                _draw_curve(ax, curve, colour_of(column), key)
            if column == 0:
                ax.set_ylabel(labels[key])
        axes[0][column].set_title(group, fontsize=10, color=colour_of(column), pad=34)
        for k, (name, first, last, _) in enumerate(blocks):
            axes[0][column].annotate(  # on three levels, so that short blocks' names do not overlap
                name, ((first + last) / 2, 1.02 + 0.08 * (k % 3)),
                xycoords=("data", "axes fraction"), ha="center", fontsize=6,
            )  # fmt: skip
        axes[-1][column].set_xlabel("trial of the course")
    _log_scale_if_wide(axes[0][0])
    reference = f"; dashed grey: {groups[0]}, for reference" if len(groups) > 1 else ""
    text = (
        f"{title}\nlearning curves: mean ± std over learners (band); filled: test trials "
        f"(unguided, shaded blocks), open: practice{reference}"
    )
    fig.suptitle(_wrapped(text, fig.get_figwidth()), fontsize=10)
    return _save(fig, path)


def _mark_blocks(ax, blocks: list[tuple[str, int, int, bool]]) -> None:
    """The test blocks of :func:`_blocks` shaded on ``ax``, and every block's start dotted."""
    for k, (_, first, last, test) in enumerate(blocks):
        if test:
            ax.axvspan(first - 0.5, last + 0.5, color="0.93", lw=0)
        if k:
            ax.axvline(first - 0.5, color="0.75", lw=0.5, ls=":")


def _log_scale_if_wide(ax) -> None:
    """A log scale on ``ax`` (ticks at 1, 2, 5 per decade) where its values span more than
    4x: a field's guided error dwarfs the tests'."""
    low, high = ax.get_ylim()
    if high > 4 * max(low, 1e-9):
        ticker = pyplot().matplotlib.ticker
        ax.set_yscale("log")
        ax.yaxis.set_major_locator(ticker.LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
        ax.yaxis.set_major_formatter(ticker.FormatStrFormatter("%g"))
        ax.yaxis.set_minor_formatter(ticker.NullFormatter())


def _wrapped(text: str, width_in: float, points: float = 10.0) -> str:
    """``text``'s lines wrapped to a figure ``width_in`` inches wide at ``points`` pt."""
    import textwrap

    chars = max(20, int(width_in * 120 / points))
    return "\n".join(textwrap.fill(line, chars) for line in text.splitlines())


def test_bars(groups: dict[str, dict[str, Any]], path: Path, title: str) -> Path:
    """Tracking RMSE of every test block per group, mean and 95 % confidence interval over
    learners, as points with whiskers joined in test order (no bars: the axis does not start
    at 0, so that the differences the study rests on show)."""
    plt = pyplot()
    tests = list(
        dict.fromkeys(
            name for entry in groups.values() for name, b in entry["blocks"].items() if b["test"]
        )
    )
    fig, ax = plt.subplots(figsize=(max(5.0, 1.8 + 1.4 * len(groups)), 4.2))
    width = 0.8 / max(1, len(tests))
    for g, entry in enumerate(groups.values()):
        points = []
        for j, test in enumerate(tests):
            described = entry["blocks"].get(test, {}).get("tracking_rmse_mm")
            if not described or described["mean"] is None:
                continue
            x, mean, ci = g + (j - (len(tests) - 1) / 2) * width, described["mean"], described["ci"]
            error = None if ci is None else [[mean - ci[0]], [ci[1] - mean]]
            colour = TEST_COLOURS.get(test, OTHER_TEST_COLOURS[j % len(OTHER_TEST_COLOURS)])
            ax.errorbar(
                x, mean, yerr=error, fmt="o", color=colour, mec="black", mew=0.5, ms=6, capsize=2,
                ecolor="0.3", label=test.replace("_", " ") if g == 0 else None,
            )  # fmt: skip
            points.append((x, mean))
        if points:
            ax.plot(*zip(*points, strict=True), color="0.7", lw=0.8, zorder=0)
    ax.set_xticks(range(len(groups)), list(groups), rotation=15)
    ax.set_ylabel("tracking RMSE (mm), unguided")
    ax.grid(axis="y", color="0.92")
    ax.set_title(
        _wrapped(f"{title}\ntests: mean and 95 % CI over learners", fig.get_figwidth(), 9),
        fontsize=9,
    )
    ax.legend(
        fontsize=8, ncol=min(len(tests), 7), frameon=False, loc="upper center",
        bbox_to_anchor=(0.5, -0.2),
    )  # fmt: skip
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
    text = _wrapped(f"{title}\nmean and 95 % CI over learners (band)", 9.0, 9)
    top_in = 0.1 + 0.16 * len(text.splitlines())  # the title (tight_layout fits the rest)
    height = 2.6 * len(curves) + 0.6 + top_in
    fig, axes = plt.subplots(len(curves), 1, figsize=(9.0, height), sharex=True)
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
            (starts[name] - 0.4, 1.0),
            xycoords=("data", "axes fraction"),
            xytext=(0, 2 + 9 * (k % 3)),  # points above the axes, whatever their height
            textcoords="offset points",
            va="bottom",
            fontsize=7,
        )
    axes[-1].set_xlabel("trial")
    axes[0].legend(fontsize=7, frameon=False, loc="best")
    fig.suptitle(text, fontsize=9)
    return _save(fig, path, rect=(0, 0, 1, 1 - top_in / height))
