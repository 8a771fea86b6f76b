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
