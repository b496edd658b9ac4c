"""The benchmark's report as terminal tables, Markdown (as in docs/evaluation.md), a bar chart, and
the per-target dump."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ...errors import MissingExtraError
from .scenes import FORMS, OUTCOMES

__all__ = ["format_report", "markdown_report", "plot_report", "table_title", "write_dump"]


def table_title(name: str, table: dict[str, Any]) -> str:
    """ "speaker <name> (<hash>), judged by <judge> (<hash>)", marked when self-judged."""
    sp, jd = table["speaker"], table["judge"]
    mark = "  [SELF-JUDGED]" if table["self_judged"] else ""
    return (
        f"speaker model: {name} ({sp['provenance']}, {sp['hash'][:12]}); "
        f"soft judge: {jd['provenance']} ({jd['hash'][:12]}){mark}"
    )


def format_report(report: dict[str, Any]) -> str:
    """The terminal tables: one per speaker model, both listeners, intervals, naturalness and
    mirror consistency."""
    lines = [
        f"{report['scenes']} scenes, {report['targets']} targets (objects sharing their class); "
        f"soft listener sigma={report['sigma']}, margin={report['margin']}; "
        "[95% bootstrap interval over scenes]",
    ]
    head = (
        f"{'method':10}{'listener':9}"
        + "".join(f"{o:>9}" for o in OUTCOMES)
        + f"{'  correct 95% CI':>18}{'natural':>9}{'by class':>9}{'mirror':>8}"
        + f"{'words':>7}{'same cls':>9}{'amb ref':>8}"
    )
    for name, table in report["tables"].items():
        lines += ["", table_title(name, table), head]
        for method, r in table["methods"].items():
            nat = r["naturalness"]
            for listener in ("soft", "strict"):
                pct = r[listener]
                lo, hi = r[f"{listener}_correct_ci95"]
                cells = (
                    "".join(f"{pct[o]:>8.1f}%" for o in OUTCOMES) + f"{f'[{lo:.1f}, {hi:.1f}]':>18}"
                )
                sp = r["speech"]
                extra = (
                    f"{nat['exact_match']:>8.1f}%{nat['class_match']:>8.1f}%"
                    f"{r['mirror_changed']:>7.1f}%{sp['words_per_expression']:>7.1f}"
                    f"{sp['same_class_references']:>8.1f}%{sp['ambiguous_references']:>8}"
                    if listener == "soft"
                    else ""
                )
                lines.append(f"{method if listener == 'soft' else '':10}{listener:9}{cells}{extra}")
    lines += [
        "",
        "soft: P(REL | o, v) x proximity from the judge model; strict: the paper's rules. "
        "natural: the (relation, reference) said matches a person's annotation of the "
        "target; by class: up to the reference's class; mirror: answers that changed "
        "beyond left/right in the mirrored scene; words: mean words per expression; same "
        "cls: expressions with a reference of the target's class; amb ref: expressions "
        "with an ambiguous reference.",
    ]
    return "\n".join(lines)


GRID_COLUMNS = (
    "sigma=0.1,margin=0.1",
    "sigma=0.3,margin=0.05",
    "sigma=0.3,margin=0.1",
    "sigma=0.3,margin=0.2",
    "sigma=1.0,margin=0.1",
)


def markdown_report(report: dict[str, Any]) -> str:
    """The tables of docs/evaluation.md: per speaker model the outcomes under both listeners,
    with 95 % intervals on "correct", then the soft listener's sigma/margin grid. Each outcome table
    follows an ``<!-- eval-table: NAME -->`` marker, which the regression test reads."""

    def ci(r: dict[str, Any], listener: str) -> str:
        lo, hi = r[f"{listener}_correct_ci95"]
        return f"{r[listener]['correct']:.1f} [{lo:.1f}, {hi:.1f}]"

    out: list[str] = []
    for name, table in report["tables"].items():
        mark = " (self-judged)" if table["self_judged"] else ""
        out += [
            f"Speaker model **{name}** (`{table['speaker']['hash'][:12]}`), soft judge "
            f"`{table['judge']['hash'][:12]}`{mark}:",
            "",
            f"<!-- eval-table: {name} -->",
            "| method | soft: correct [95% CI] | unclear | wrong | none "
            "| strict: correct [95% CI] | unclear | wrong | natural | mirror changed |",
            "|---|---|---|---|---|---|---|---|---|---|",
        ]
        for method, r in table["methods"].items():
            soft, strict = r["soft"], r["strict"]
            out.append(
                f"| {method} | {ci(r, 'soft')} | {soft['unclear']:.1f} | {soft['wrong']:.1f} "
                f"| {soft['none']:.1f} | {ci(r, 'strict')} | {strict['unclear']:.1f} "
                f"| {strict['wrong']:.1f} | {r['naturalness']['exact_match']:.1f} "
                f"| {r['mirror_changed']:.1f} |"
            )
        out.append("")
    out += [
        "Forms said (% of targets):",
        "",
        "| table | method | " + " | ".join(f.replace("_", " ") for f in FORMS) + " |",
        "|---|---|" + "---|" * len(FORMS),
    ]
    for name, table in report["tables"].items():
        for method, r in table["methods"].items():
            f = r["forms"]
            out.append(f"| {name} | {method} | " + " | ".join(f"{f[k]:.1f}" for k in FORMS) + " |")
    out += [
        "",
        "How each method talks: the expressions marked unique (% of targets, and of those % "
        "soft correct), the others (% soft wrong), the mean words per expression, the "
        "expressions with a reference of the target's own class (%), and those with an "
        "ambiguous reference (a count: said with no qualifier while its class has several "
        "objects besides the target):",
        "",
        "<!-- talk-table -->",
        "| table | method | unique | unique: soft correct | not unique: soft wrong | words "
        "| same-class references | ambiguous references |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, table in report["tables"].items():
        for method, r in table["methods"].items():
            u, nu, sp = r["unique"], r["not_unique"], r["speech"]
            out.append(
                f"| {name} | {method} | {u['share']:.1f} | {u['soft_correct']:.1f} "
                f"| {nu['soft_wrong']:.1f} | {sp['words_per_expression']:.1f} "
                f"| {sp['same_class_references']:.1f} | {sp['ambiguous_references']} |"
            )
    out += [
        "",
        "Soft-listener correct % by sigma and margin (the default is sigma=0.3, m=0.1):",
        "",
        "| table | method | " + " | ".join(c.replace(",", ", ") for c in GRID_COLUMNS) + " |",
        "|---|---|" + "---|" * len(GRID_COLUMNS),
    ]
    for name, table in report["tables"].items():
        for method, r in table["methods"].items():
            g = r["soft_correct_by_sigma_margin"]
            out.append(
                f"| {name} | {method} | " + " | ".join(f"{g[c]:.1f}" for c in GRID_COLUMNS) + " |"
            )
    return "\n".join(out) + "\n"


def plot_report(report: dict[str, Any], path: str | Path) -> Path:
    """A bar chart: one row per speaker model, one column per listener, each method's
    correct / unclear / wrong / none shares."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as e:
        raise MissingExtraError("plotting", "viz") from e
    colours = {"correct": "#2e7d32", "unclear": "#f9a825", "wrong": "#c62828", "none": "#9e9e9e"}
    tables = report["tables"]
    fig, axes = plt.subplots(
        len(tables), 2, figsize=(11, 3.8 * len(tables)), sharey=True, squeeze=False
    )
    for row, (tname, table) in zip(axes, tables.items()):
        names = list(table["methods"])
        for ax, listener in zip(row, ("soft", "strict")):
            bottom = np.zeros(len(names))
            for o in OUTCOMES:
                vals = np.array([table["methods"][n][listener][o] for n in names])
                ax.bar(names, vals, bottom=bottom, color=colours[o], label=o)
                bottom += vals
            mark = " (self-judged)" if table["self_judged"] and listener == "soft" else ""
            ax.set_title(f"speaker: {tname} — {listener} listener{mark}", fontsize=10)
            ax.set_ylim(0, 100)
        row[0].set_ylabel("% of targets")
    axes[0][1].legend(loc="upper right", fontsize=8)
    fig.suptitle(f"{report['targets']} ambiguous targets in {report['scenes']} scenes")
    fig.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def write_dump(path: str | Path) -> tuple[Callable[[dict[str, Any]], None], Any]:
    """A JSON-lines writer for the per-target dump, and the file to close."""
    f = open(path, "w", encoding="utf-8")  # closed by the caller

    def write(row: dict[str, Any]) -> None:
        f.write(json.dumps(row) + "\n")

    return write, f
