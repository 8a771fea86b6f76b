"""The --suite report (markdown) and the --plots figures (PNG, via matplotlib)."""

from __future__ import annotations

from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any

import numpy as np

from robotask.core.artifacts import atomic_write_text
from robotask.core.loop.babyai import summary
from robotask.core.rules import RuleName, rule_class
from robotask.core.strategies import learns_profile
from robotask.core.thesis import thesis_accuracy

if TYPE_CHECKING:
    from robotask.core.loop.evaluation import Row


def write_report(out: Path, results: list) -> Path:
    """A markdown report: one table per thesis table, ours beside the thesis' figure."""
    out.mkdir(parents=True, exist_ok=True)
    lines = ["# robotask evaluation: the thesis' experiments", ""]
    current = None
    for table, row, dists in results:
        if table != current:
            current = table
            lines += [
                "",
                f"## Table {table}",
                "",
                "| world | strategy | setting | dists | accuracy | thesis | Δ | env steps | optimal | questions | "
                "wrong "
                "pickups | translation errors |",
                "|---|---|---|---|---|---|---|---|---|---|---|---|",
            ]
        ref = thesis_accuracy(row.world, row.strategy, row.setting, row.translator, dists)
        lines.append(
            f"| {row.world} | {row.strategy}{' +T5' if row.translator else ''} | {row.setting} | "
            f"{', '.join(f'{k} {v}' for k, v in dists.items()) or '-'} | {row.accuracy:.2%} ± {row.accuracy_std:.2%} | "
            f"{f'{ref[0]:.2%}' if ref else '-'} | {f'{row.accuracy - ref[0]:+.2%}' if ref else '-'} | "
            f"{row.env_steps:.2f} | "
            f"{row.optimal_steps:.2f} | {row.questions:.2f} | {row.wrong_pickups:.2f} | {row.translation_errors:.2f} |"
        )
    lines += [
        "",
        f"Episodes per row: {results[0][1].episodes} per run and ambiguity class (a row over all classes has that "
        f"many for each class of its world) x {results[0][1].runs} runs."
        if results
        else "",
    ]

    path = out / "report.md"
    atomic_write_text(path, "\n".join(lines) + "\n")
    write_plots(out, results, None)
    return path


def pyplot() -> ModuleType:
    """matplotlib's pyplot, drawing to files (the 'Agg' backend): imported only where plots are drawn, since it
    is an optional extra and slow to import."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


class _Figures:
    """Where the figures of a report go: each saved as a PNG, the paths kept in order."""

    def __init__(self, directory: Path) -> None:
        plt = pyplot()
        directory.mkdir(parents=True, exist_ok=True)
        self.directory, self.plt, self.np, self.written = directory, plt, np, []

    def save(self, fig: Any, name: str, legend_below: bool | float = False) -> None:
        """Write ``fig``; ``legend_below``: leave room under the panels for a legend (a fraction of the height)."""
        path = self.directory / name
        room = 0.08 if legend_below is True else float(legend_below)
        fig.tight_layout(rect=(0, room, 1, 1) if legend_below else None)
        fig.savefig(path, dpi=110)
        self.plt.close(fig)
        self.written.append(path)


def write_plots(directory: Path, results: list, values: dict | None = None) -> list[Path]:
    """PNG figures of an evaluation: accuracy beside the thesis' figure (error bars over runs), steps beside the
    planner's optimum, questions and wrong pickups per row, and the preference learning curves with the uncounted
    initialisation episodes shaded (like the thesis' Figures 4.2-4.13)."""
    figs = _Figures(directory)
    _row_plots(figs, results)
    pref = [(t, r, d) for t, r, d in results if learns_profile(r.strategy) and r.preference_error]
    if pref:
        _preference_plot(figs, pref)
    _profile_plots(figs, pref)
    return figs.written


def _row_plots(figs: _Figures, results: list) -> None:
    """Per world: accuracy beside the thesis, steps beside the optimum, questions and wrong pickups, per row."""
    plt, np, save = figs.plt, figs.np, figs.save

    def name(table: str, r: Row, dists: dict) -> str:
        rule = "" if rule_class(r.rule).thesis_protocol else f" {r.rule} {r.risk:g}"
        user = " ".join(f"{k[0]}:{v}" for k, v in dists.items())
        return f"{r.strategy}{' +T5' if r.translator else ''}{rule}\nsetting {r.setting}" + (
            f"\n{user}" if user else ""
        )

    by_world: dict[str, list] = {}
    for table, r, dists in results:
        by_world.setdefault(r.world, []).append((table, r, dists))
    for world, entries in by_world.items():
        refs = [
            thesis_accuracy(r.world, r.strategy, r.setting, r.translator, d)
            if rule_class(r.rule).thesis_protocol
            else None
            for _, r, d in entries
        ]
        plots = (
            (
                "accuracy",
                "accuracy (%)",
                f"accuracy per row, {world}-attribute world",
                "%.1f",
                [
                    (
                        "robotask (± sd over runs)",
                        [r.accuracy * 100 for _, r, _ in entries],
                        None,
                        [r.accuracy_std * 100 if r.runs > 1 else 0 for _, r, _ in entries],
                    ),
                    ("thesis", [ref[0] * 100 if ref else None for ref in refs], "tab:grey", None),
                ],
            ),
            (
                "env_steps",
                "environment steps per episode",
                f"environment steps against the optimum, {world}-attribute world",
                "%.2f",
                [
                    ("robotask: steps per episode", [r.env_steps for _, r, _ in entries], None, None),
                    (
                        "optimum: the planner's shortest path",
                        [r.optimal_steps for _, r, _ in entries],
                        "tab:green",
                        None,
                    ),
                ],
            ),
            (
                "questions",
                "per episode",
                f"questions and wrong pickups, {world}-attribute world",
                "%.3f",
                [
                    ("questions per episode", [r.questions for _, r, _ in entries], None, None),
                    ("wrong pickups per episode", [r.wrong_pickups for _, r, _ in entries], "tab:red", None),
                ],
            ),
        )
        labels = [name(t, r, d) for t, r, d in entries]
        tables = [f"Table {t}" if t else "" for t, _, _ in entries]
        for stem, ylabel, title, fmt, series in plots:
            save(_bar_panels(plt, np, labels, series, ylabel, title, fmt, tables), f"{stem}_{world}.png")


ATTEMPTS_WINDOW = 10
"""Episodes the attempts panel averages over: the raw series of 0/1 retries is noise a reader cannot follow."""


def _rolling_mean(np: ModuleType, values: list[float], window: int) -> Any:
    """The mean of each episode and up to ``window - 1`` before it (the first ones over what there is)."""
    x = np.asarray(values, dtype=float)
    sums = np.cumsum(np.concatenate([[0.0], x]))
    ends = np.arange(1, len(x) + 1)
    starts = np.maximum(0, ends - window)
    return (sums[ends] - sums[starts]) / (ends - starts)


def _preference_plot(figs: _Figures, pref: list) -> None:
    """The preference learning curves and the attempts per episode of the rows that learn a profile."""
    plt, np, save = figs.plt, figs.np, figs.save
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 6))
    for t, r, d in pref:
        user = ", ".join(f"{k} {v}" for k, v in d.items()) or "uniform user"
        label = f"{r.world} {r.strategy}{' +T5' if r.translator else ''}, setting {r.setting}, {user}" + (
            f" (Table {t})" if t else ""
        )
        a1.plot(np.arange(1, len(r.preference_error) + 1), r.preference_error, label=label, linewidth=1)
        a2.plot(
            np.arange(1, len(r.attempts) + 1),
            _rolling_mean(np, r.attempts, ATTEMPTS_WINDOW),
            label=label,
            linewidth=1.2,
        )
    init = pref[0][1].init_episodes
    for ax in (a1, a2):
        if init:
            ax.axvspan(0.5, init + 0.5, color="grey", alpha=0.15, label="initialisation (not counted)")
        ax.set_xlabel("episode")
    a1.set_ylabel("mean absolute error of the learned preferences")
    a1.set_title("how fast the profile learns the user")
    a2.set_ylabel("pickups until the wanted object (1 = first try)")
    a2.set_title(f"attempts per episode (mean of the last {ATTEMPTS_WINDOW})")
    fig.legend(*a2.get_legend_handles_labels(), fontsize=7, loc="lower center", ncol=2)  # below both panels
    save(fig, "preference_learning.png", legend_below=0.22)


def _profile_plots(figs: _Figures, pref: list) -> None:
    """Learned against true preferences, one figure per row that learnt a profile."""
    plt, np, save = figs.plt, figs.np, figs.save
    for i, (t, r) in enumerate((t, r) for t, r, _ in pref if r.learned_profile):
        classes = list(r.learned_profile)
        fig, axes = plt.subplots(1, len(classes), figsize=(4.5 * len(classes), 3.5))
        axes_list = list(np.atleast_1d(axes))
        for ax, cls in zip(axes_list, classes):
            values = list(r.true_profile[cls])
            xs = np.arange(len(values))
            ax.bar(xs - 0.2, [r.true_profile[cls][v] for v in values], width=0.4, label="the simulated user's")
            ax.bar(xs + 0.2, [r.learned_profile[cls][v] for v in values], width=0.4, label="learned")
            ax.set_xticks(xs, values, fontsize=8)
            ax.set_ylabel("probability")
            ax.set_title(cls)
        axes_list[-1].legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.0, 1.0))
        fig.suptitle(
            f"learned against true preferences: {r.world} {r.strategy}{' +T5' if r.translator else ''}"
            + (f" (Table {t})" if t else ""),
            fontsize=10,
        )
        save(fig, f"profile_{i}_{r.world}_{r.strategy.replace('+', '')}.png")


BARS_PER_PANEL = 12
"""At most this many rows in one panel of a bar plot; more rows get more panels, one under the other."""


def _bar_panels(
    plt: ModuleType,
    np: ModuleType,
    labels: list[str],
    series: list[tuple],
    ylabel: str,
    title: str,
    fmt: str,
    groups: list[str] | None = None,
):
    """Grouped bars, one group per row, at most :data:`BARS_PER_PANEL` groups a panel, a panel per group of rows
    (``groups``, e.g. the thesis table of each row, consecutive rows of one group together); each bar carries its
    number, the axis starts at zero, and the legend stands outside the data. ``series``: (label, values, colour,
    error bars); a value of None draws no bar (a row without a thesis figure), and a series with none is left out."""
    series = [s for s in series if any(v is not None for v in s[1])]
    groups = groups or [""] * len(labels)
    runs: list[tuple[str, list[int]]] = []
    for i, g in enumerate(groups):
        if not runs or runs[-1][0] != g:
            runs.append((g, []))
        runs[-1][1].append(i)
    chunks = [
        range(idx[k], idx[min(k + BARS_PER_PANEL, len(idx)) - 1] + 1)
        for _, idx in runs
        for k in range(0, len(idx), BARS_PER_PANEL)
    ] or [range(0)]
    names = [groups[c[0]] if len(c) else "" for c in chunks]
    width = 0.8 / max(1, len(series))
    fig, axes = plt.subplots(
        len(chunks),
        1,
        figsize=(max(7.0, 1.3 * min(len(labels), BARS_PER_PANEL) + 3.5), 3.8 * len(chunks)),
        squeeze=False,
    )
    top = max(
        [v + (e[i] if e else 0) for _, vals, _, e in series for i, v in enumerate(vals) if v is not None] + [1e-9]
    )
    for ax, chunk, group in zip(axes[:, 0], chunks, names):
        x = np.arange(len(chunk))
        if group:
            ax.set_title(group, fontsize=9, loc="left")
        for k, (label, vals, colour, err) in enumerate(series):
            idx = [i for i in chunk if vals[i] is not None]
            pos = np.array([list(chunk).index(i) for i in idx]) + (k - (len(series) - 1) / 2) * width
            bars = ax.bar(
                pos,
                [vals[i] for i in idx],
                width,
                label=label,
                color=colour,
                yerr=[err[i] for i in idx] if err else None,
                capsize=3 if err else 0,
            )
            ax.bar_label(bars, fmt=fmt, fontsize=6, padding=2, rotation=90 if len(series) > 1 else 0)
        ax.set_ylim(0, top * 1.15)
        ax.set_xlim(-0.5, max(len(chunk), 6) - 0.5)  # a short panel keeps the bars' width, on the left
        ax.set_ylabel(ylabel)
        ax.set_xticks(x, [labels[i] for i in chunk], fontsize=7)
    fig.suptitle(title)
    axes[0, 0].legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    return fig


def _label(row: Row) -> str:
    rule = rule_class(row.rule)
    if rule.thesis_protocol:
        return f"{row.strategy} thesis rule"
    return f"{row.strategy} {rule.label(row.risk, row.half_life)}" + (
        ", population prior" if row.prior == "population" else ""
    )


def _windows(curve: list[float], size: int = 10) -> list[float]:
    return [sum(curve[i : i + size]) / len(curve[i : i + size]) for i in range(0, len(curve), size)]


def write_beyond_report(out: Path, results: list) -> Path:
    """The report of ``eval --suite beyond``: calibration, cold start and drift, with their plots."""
    out.mkdir(parents=True, exist_ok=True)
    lines = [
        "# robotask evaluation beyond the thesis",
        "",
        "Two-attribute world, setting 2, skewed colour and type. Wrong pickups and questions are per episode; "
        "confirmations (picks read back) are counted apart from questions.",
        "",
    ]
    by: dict[str, list] = {}
    for experiment, row, _ in results:
        by.setdefault(experiment, []).append(row)
    head = "| rule | questions | wrong pickups | first pick right | confirmations | accuracy |"
    for experiment, rows in by.items():
        lines += [f"## {experiment}", "", head, "|---|---|---|---|---|---|"]
        if experiment == "cold start":
            for r in rows:
                lines.append(
                    f"| {_label(r)}, first 10 episodes | {sum(r.questions_curve[:10]) / 10:.3f} | "
                    f"{sum(r.wrong_curve[:10]) / 10:.3f} | | | |"
                )
        for r in rows:
            lines.append(
                f"| {_label(r)} | {r.questions:.3f} | {r.wrong_pickups:.3f} | {r.first_pick_accuracy:.1%} | "
                f"{r.confirmations:.2f} | {r.accuracy:.2%} |"
            )
        if experiment == "drift":
            lines += [
                "",
                f"Wrong pickups and questions in windows of 10 counted episodes (the taste changes at episode "
                f"{rows[0].switch_at}):",
                "",
            ]
            for r in rows:
                lines.append(
                    f"- {_label(r)}: wrong "
                    + " ".join(f"{x:.2f}" for x in _windows(r.wrong_curve))
                    + "; questions "
                    + " ".join(f"{x:.2f}" for x in _windows(r.questions_curve))
                )
        lines.append("")
    if results:
        lines.append(f"Runs per row: {results[0][1].runs}.")
    path = out / "report.md"
    atomic_write_text(path, "\n".join(lines) + "\n")
    write_beyond_plots(out, by)
    return path


def write_beyond_plots(directory: Path, by: dict[str, list]) -> list[Path]:
    """The beyond suite's figures: calibration, cold start and drift, each where its rows were run."""
    figs = _Figures(directory)
    for experiment, plot in (
        ("calibration", _calibration_plot),
        ("cold start", _cold_start_plot),
        ("drift", _drift_plot),
    ):
        if by.get(experiment):
            plot(figs, by[experiment])
    return figs.written


def _calibration_plot(figs: _Figures, rows: list) -> None:
    """Measured wrong pickups against the risk set, and questions against wrong pickups, per rule."""
    plt = figs.plt
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
    for rule, marker in ((RuleName.RISK, "o-"), (RuleName.ORACLE, "s--")):
        rs = sorted((r for r in rows if r.rule == rule), key=lambda r: r.risk)
        if rs:
            a1.plot([r.risk for r in rs], [r.wrong_pickups for r in rs], marker, label=f"{rule} rule")
            a2.plot([r.wrong_pickups for r in rs], [r.questions for r in rs], marker, label=f"{rule} rule")
            if rule == RuleName.RISK:  # the oracle's points share the risks: one label per risk
                for r in rs:
                    a2.annotate(
                        f"risk {r.risk:g}",
                        (r.wrong_pickups, r.questions),
                        fontsize=7,
                        xytext=(4, 4),
                        textcoords="offset points",
                    )
    risks = sorted({r.risk for r in rows if r.risk})
    if risks:
        a1.plot(risks, [x + 0.01 for x in risks], ":", color="grey", label="target: risk + 0.01")
    for r in rows:
        if rule_class(r.rule).thesis_protocol:
            a2.plot([r.wrong_pickups], [r.questions], "k*", markersize=12, label="thesis rule")
    a1.set(xlabel="risk set", ylabel="wrong pickups per episode", title="calibration: measured wrong pickups")
    a2.set(xlabel="wrong pickups per episode", ylabel="questions per episode", title="questions against wrong pickups")
    for ax in (a1, a2):
        ax.set_xlim(left=0)
        ax.set_ylim(bottom=0)
    a1.legend(fontsize=8)
    a2.legend(fontsize=8)
    figs.save(fig, "calibration.png")


def _cold_start_plot(figs: _Figures, rows: list) -> None:
    """A new user's questions and wrong pickups, episode by episode, with and without the pooled prior."""
    plt = figs.plt
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
    for r in rows:
        name = "population prior" if r.prior == "population" else "uniform prior"
        a1.plot(range(1, len(r.questions_curve) + 1), r.questions_curve, marker="o", label=name)
        a2.plot(range(1, len(r.wrong_curve) + 1), r.wrong_curve, marker="o", label=name)
    a1.set(xlabel="episode of a new user", ylabel="questions (mean over runs)", title="cold start: questions")
    a2.set(xlabel="episode of a new user", ylabel="wrong pickups (mean over runs)", title="cold start: wrong pickups")
    for ax in (a1, a2):
        ax.set_ylim(bottom=0, top=max(0.05, ax.get_ylim()[1]))  # from zero; a flat zero curve still shows
        ax.xaxis.set_major_locator(plt.MaxNLocator(integer=True))  # episodes are counted
    fig.legend(*a1.get_legend_handles_labels(), loc="lower center", ncol=2, fontsize=8)  # below, off the data
    figs.save(fig, "cold_start.png", legend_below=True)


def _drift_plot(figs: _Figures, rows: list) -> None:
    """Wrong pickups and questions in windows of 10 episodes, around the change of taste."""
    plt = figs.plt
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4))
    for r in rows:
        w, q = _windows(r.wrong_curve), _windows(r.questions_curve)
        x = [10 * i + 5 for i in range(len(w))]
        a1.plot(x, w, marker="o", label=_label(r))
        a2.plot(x, q, marker="o", label=_label(r))
    for ax in (a1, a2):
        if rows[0].switch_at is not None:
            ax.axvline(rows[0].switch_at, color="grey", linestyle=":", label="taste changes")
    a1.set(xlabel="counted episode", ylabel="wrong pickups per episode (windows of 10)", title="drift: wrong pickups")
    a2.set(xlabel="counted episode", ylabel="questions per episode (windows of 10)", title="drift: questions")
    a1.legend(fontsize=7)
    figs.save(fig, "drift.png")


def babyai_plot(results: dict, directory: Path) -> Path:
    """One PNG: success per level (robotask beside minigrid's BabyAIBot, each bar labelled with its number, the axis
    from 0 to 100 %), and mean steps on the episodes both solved."""
    plt = pyplot()
    rows = [summary(eps) for eps in results.values()]
    names = [r["level"].removeprefix("BabyAI-").removesuffix("-v0").removesuffix("-v1") for r in rows]
    x = np.arange(len(rows))
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(max(7.0, 0.55 * len(rows) + 2), 7.5), sharex=True)
    for ax, key, bot_key, label in (
        (a1, "success", "bot_success", "success (%)"),
        (a2, "mean_steps_same_episodes", "bot_mean_steps_same_episodes", "mean steps"),
    ):
        ours = [100 * (r[key] or 0) if key == "success" else (r[key] or 0) for r in rows]
        bot = [100 * (r[bot_key] or 0) if key == "success" else (r[bot_key] or 0) for r in rows]
        b1 = ax.bar(x - 0.2, ours, 0.4, label="robotask")
        b2 = ax.bar(x + 0.2, bot, 0.4, label="BabyAIBot", color="grey")
        for bars in (b1, b2):
            ax.bar_label(bars, fmt="%.1f" if key == "success" else "%.1f", fontsize=6, rotation=90, padding=2)
        ax.set_ylabel(label)
        ax.set_ylim(0, (110 if key == "success" else max([*ours, *bot, 1]) * 1.25))
    a1.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0))
    a2.set_xticks(x, names, rotation=60, ha="right", fontsize=8)
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / "babyai.png"
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
