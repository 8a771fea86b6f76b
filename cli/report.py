"""The --suite report (markdown) and the --plots figures (PNG, via matplotlib)."""

from __future__ import annotations

from pathlib import Path

from robotask.core.thesis import thesis_accuracy


def write_report(out: Path, results: list) -> Path:
    """A markdown report: one table per thesis table, ours beside the thesis' figure."""
    out.mkdir(parents=True, exist_ok=True)
    lines = ["# robotask evaluation: the thesis' experiments", ""]
    current = None
    for table, row, dists in results:
        if table != current:
            current = table
            lines += ["", f"## Table {table}", "",
                      "| world | strategy | setting | dists | accuracy | thesis | Δ | env steps | optimal | questions | wrong pickups | translation errors |",
                      "|---|---|---|---|---|---|---|---|---|---|---|---|"]
        ref = thesis_accuracy(row.world, row.strategy, row.setting, row.translator, dists)
        lines.append(
            f"| {row.world} | {row.strategy}{' +T5' if row.translator else ''} | {row.setting} | "
            f"{', '.join(f'{k} {v}' for k, v in dists.items()) or '-'} | {row.accuracy:.2%} ± {row.accuracy_std:.2%} | "
            f"{f'{ref[0]:.2%}' if ref else '-'} | {f'{row.accuracy - ref[0]:+.2%}' if ref else '-'} | {row.env_steps:.2f} | "
            f"{row.optimal_steps:.2f} | {row.questions:.2f} | {row.wrong_pickups:.2f} | {row.translation_errors:.2f} |"
        )
    lines += ["", f"Episodes per row: {results[0][1].episodes} per run x {results[0][1].runs} runs." if results else ""]
    path = out / "report.md"
    tmp = path.with_suffix(".md.tmp")
    tmp.write_text("\n".join(lines) + "\n")
    tmp.replace(path)
    write_plots(out, results, None)
    return path


def write_plots(directory: Path, results: list, values: dict | None) -> list[Path]:
    """PNG figures like the thesis' Figures 4.2-4.13."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    directory.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []

    def save(fig, name: str) -> None:
        path = directory / name
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)

    if values:
        for world, vf in sorted(values.items()):
            success = vf.manifest.get("metrics", {}).get("base_task_success") or {}
            if success:
                fig, ax = plt.subplots(figsize=(6, 3))
                ax.bar([k[7:] for k in success], [v * 100 for v in success.values()])
                ax.set_ylim(0, 100)
                ax.set_ylabel("greedy success (%)")
                ax.set_title(f"base tasks, {world}-attribute world")
                save(fig, f"base_tasks_{world}.png")

    rows = [r for _, r, _ in results]
    for metric, label in (("env_steps", "environment interactions"), ("questions", "user interactions (questions)")):
        groups = {}
        for r in rows:
            groups.setdefault(r.world, []).append(r)
        for world, rs in groups.items():
            fig, ax = plt.subplots(figsize=(7, 3))
            names = [f"{r.strategy}{'+T5' if r.translator else ''}\n{r.setting}" for r in rs]
            ax.bar(range(len(rs)), [getattr(r, metric) for r in rs])
            ax.set_xticks(range(len(rs)), names, fontsize=6)
            ax.set_ylabel(label)
            ax.set_title(f"{label}, {world}-attribute world")
            save(fig, f"{metric}_{world}.png")

    pref_rows = [r for r in rows if r.strategy in ("up", "up+q") and r.preference_error]
    if pref_rows:
        fig, (a1, a2) = plt.subplots(1, 2, figsize=(9, 3))
        for r in pref_rows:
            label = f"{r.world} {r.strategy}{' +T5' if r.translator else ''}"
            a1.plot(r.preference_error, label=label, linewidth=0.8)
            a2.plot(r.attempts, label=label, linewidth=0.8)
        a1.set_xlabel("episode")
        a1.set_ylabel("preference error (MAE)")
        a2.set_xlabel("episode")
        a2.set_ylabel("attempts")
        a1.legend(fontsize=5)
        save(fig, "preference_learning.png")
    for i, r in enumerate(r for r in pref_rows if r.learned_profile):
        classes = list(r.learned_profile)
        fig, axes = plt.subplots(1, len(classes), figsize=(4 * len(classes), 3))
        for ax, cls in zip(axes if len(classes) > 1 else [axes], classes):
            values = list(r.true_profile[cls])
            x = range(len(values))
            ax.bar([v - 0.2 for v in x], [r.true_profile[cls][v] for v in values], width=0.4, label="true")
            ax.bar([v + 0.2 for v in x], [r.learned_profile[cls][v] for v in values], width=0.4, label="learned")
            ax.set_xticks(list(x), values, fontsize=7)
            ax.set_title(cls)
        axes_list = axes if len(classes) > 1 else [axes]
        axes_list[0].legend(fontsize=6)
        fig.suptitle(f"learned vs true profile: {r.world} {r.strategy}{' +T5' if r.translator else ''}", fontsize=9)
        save(fig, f"profile_{i}_{r.world}_{r.strategy.replace('+', '')}.png")
    return written


def _label(row) -> str:
    if row.rule == "thesis":
        return f"{row.strategy} thesis rule"
    extra = f", half-life {row.half_life:g}" if row.rule == "risk" else ""
    extra += ", population prior" if row.prior == "population" else ""
    return f"{row.strategy} {row.rule} {row.risk:g}{extra}"


def _windows(curve: list[float], size: int = 10) -> list[float]:
    return [sum(curve[i:i + size]) / len(curve[i:i + size]) for i in range(0, len(curve), size)]


def write_beyond_report(out: Path, results: list) -> Path:
    """The report of ``eval --suite beyond``: calibration, cold start and drift, with their plots."""
    from robotask.core.artifacts import atomic_write_text

    out.mkdir(parents=True, exist_ok=True)
    lines = ["# robotask evaluation beyond the thesis", "",
             "Two-attribute world, setting 2, skewed colour and type. Wrong pickups and questions are per episode; "
             "confirmations (picks read back) are counted apart from questions.", ""]
    by: dict[str, list] = {}
    for experiment, row, _ in results:
        by.setdefault(experiment, []).append(row)
    head = "| rule | questions | wrong pickups | first pick right | confirmations | accuracy |"
    for experiment, rows in by.items():
        lines += [f"## {experiment}", "", head, "|---|---|---|---|---|---|"]
        if experiment == "cold start":
            for r in rows:
                lines.append(f"| {_label(r)}, first 10 episodes | {sum(r.questions_curve[:10]) / 10:.3f} | "
                             f"{sum(r.wrong_curve[:10]) / 10:.3f} | | | |")
        for r in rows:
            lines.append(f"| {_label(r)} | {r.questions:.3f} | {r.wrong_pickups:.3f} | {r.first_pick_accuracy:.1%} | "
                         f"{r.confirmations:.2f} | {r.accuracy:.2%} |")
        if experiment == "drift":
            lines += ["", f"Wrong pickups and questions in windows of 10 counted episodes (the taste changes at episode "
                      f"{rows[0].switch_at}):", ""]
            for r in rows:
                lines.append(f"- {_label(r)}: wrong " + " ".join(f"{x:.2f}" for x in _windows(r.wrong_curve))
                             + "; questions " + " ".join(f"{x:.2f}" for x in _windows(r.questions_curve)))
        lines.append("")
    if results:
        lines.append(f"Runs per row: {results[0][1].runs}.")
    path = out / "report.md"
    atomic_write_text(path, "\n".join(lines) + "\n")
    write_beyond_plots(out, by)
    return path


def write_beyond_plots(directory: Path, by: dict[str, list]) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written: list[Path] = []

    def save(fig, name: str) -> None:
        fig.tight_layout()
        fig.savefig(directory / name, dpi=110)
        plt.close(fig)
        written.append(directory / name)

    rows = by.get("calibration", [])
    if rows:
        fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
        for rule, marker in (("risk", "o-"), ("oracle", "s--")):
            rs = sorted((r for r in rows if r.rule == rule), key=lambda r: r.risk)
            if rs:
                a1.plot([r.risk for r in rs], [r.wrong_pickups for r in rs], marker, label=f"{rule} rule")
                a2.plot([r.wrong_pickups for r in rs], [r.questions for r in rs], marker, label=f"{rule} rule")
                for r in rs:
                    a2.annotate(f"{r.risk:g}", (r.wrong_pickups, r.questions), fontsize=7, xytext=(3, 3), textcoords="offset points")
        risks = sorted({r.risk for r in rows if r.risk})
        if risks:
            a1.plot(risks, [x + 0.01 for x in risks], ":", color="grey", label="target: risk + 0.01")
        for r in rows:
            if r.rule == "thesis":
                a2.plot([r.wrong_pickups], [r.questions], "k*", markersize=12, label="thesis rule")
        a1.set(xlabel="risk set", ylabel="wrong pickups per episode", title="calibration: measured wrong pickups")
        a2.set(xlabel="wrong pickups per episode", ylabel="questions per episode", title="questions against wrong pickups")
        a1.legend(fontsize=8)
        a2.legend(fontsize=8)
        save(fig, "calibration.png")
    rows = by.get("cold start", [])
    if rows:
        fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
        for r in rows:
            name = "population prior" if r.prior == "population" else "uniform prior"
            a1.plot(range(1, len(r.questions_curve) + 1), r.questions_curve, marker="o", label=name)
            a2.plot(range(1, len(r.wrong_curve) + 1), r.wrong_curve, marker="o", label=name)
        a1.set(xlabel="episode of a new user", ylabel="questions (mean over runs)", title="cold start: questions")
        a2.set(xlabel="episode of a new user", ylabel="wrong pickups (mean over runs)", title="cold start: wrong pickups")
        a1.legend(fontsize=8)
        save(fig, "cold_start.png")
    rows = by.get("drift", [])
    if rows:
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
        save(fig, "drift.png")
    return written
