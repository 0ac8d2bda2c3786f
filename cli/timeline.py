"""Timelines drawn as the paper's figure: one row per robot, a bar per goal coloured by class,
hatched where the goal was formulated from a promise; promises and locks beneath."""
from __future__ import annotations

import warnings
from pathlib import Path

from promisecheck.model.errors import InputError
from promisecheck.model.simulate import Run, goal_intervals, promise_intervals

COLOURS = {"FILL-CONTAINER": "#8dd3c7", "DELIVER": "#fdb462", "START-MACHINE": "#bebada",
           "CLEAN-MACHINE": "#fb8072", "DELIVER-XENONITE": "#80b1d3"}
FALLBACK = ("#b3de69", "#fccde5", "#d9d9d9", "#bc80bd", "#ccebc5", "#ffed6f")
MAX_WIDTH_INCHES = 120.0
"""Long runs are squeezed into this width: beyond it the PNG would exceed matplotlib's limit."""


def _colour(family: str, known: dict[str, str]) -> str:
    if family not in known:
        known[family] = COLOURS.get(family, FALLBACK[len(known) % len(FALLBACK)])
    return known[family]


def draw_timeline(run: Run, path: str | Path, title: str | None = None,
                  show_promises: bool = True, loop: int | None = None) -> Path:
    """Write a PNG of the run (into an existing folder: none is created).  A light bar spans
    formulation to dispatch, a solid bar dispatch to the goal's end; the label is the goal,
    with its outcome when not COMPLETED.  A lasso (`loop`: the state the last one returns
    to) is shaded from that state's time to the end, with an arrow back."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    out = Path(path)
    if out.suffix.lower() != ".png":
        raise InputError(f"timeline file must end in .png, got '{out.name}'", source=str(out))
    scn = run.scenario
    end = max(run.final.now, 1)
    rows = list(scn.agents)
    prom = list(promise_intervals(run)) if show_promises else []
    height = 1.2 + 0.9 * len(rows) + (0.25 * min(len(prom), 40) if prom else 0)
    fig, ax = plt.subplots(figsize=(min(max(10.0, end / 18), MAX_WIDTH_INCHES), height))
    known: dict[str, str] = {}
    for iv in goal_intervals(run):
        y = rows.index(iv.agent)
        if iv.dispatched is None:   # rejected or failed before dispatch: a tick, no label
            ax.plot([iv.formulated], [y + 0.3], marker="v", markersize=2.5, color="#999999")
            continue
        start = iv.dispatched if iv.dispatched is not None else iv.finished or end
        stop = iv.finished if iv.finished is not None else end
        colour = _colour(iv.family, known)
        if start > iv.formulated:
            ax.barh(y, start - iv.formulated, left=iv.formulated, height=0.5, color=colour,
                    alpha=0.35, edgecolor="none")
        ax.barh(y, max(stop - start, 0.4), left=start, height=0.5, color=colour,
                edgecolor="black", linewidth=0.6, hatch="///" if iv.promise_based else None)
        text = iv.label if iv.outcome in ("COMPLETED", "UNKNOWN") else f"{iv.label} {iv.outcome}"
        ax.text(start + 0.3, y + 0.33, text, fontsize=5.5, rotation=18, va="bottom")
    for i, (agent, lit, t0, valid) in enumerate(prom[:40]):
        y = len(rows) + 0.2 + 0.25 * i
        ax.plot([t0, valid], [y, y], color="#555555", linewidth=1.2)
        ax.plot([valid], [y], marker="|", color="black")
        ax.text(valid + 0.5, y, f"{agent}: {lit}", fontsize=5, va="center")
    if loop is not None:
        t_loop = run.states[loop].now
        ax.axvspan(t_loop, max(end, t_loop + 0.5), color="#f4d03f", alpha=0.25, zorder=0)
        ax.annotate("", xy=(t_loop, -0.6), xytext=(max(end, t_loop + 0.5), -0.6),
                    arrowprops={"arrowstyle": "->", "color": "#b7950b"})
        ax.text(t_loop, -0.75, f"loop: from t={run.final.now} back to t={t_loop}, forever",
                fontsize=6, color="#7d6608")
    ax.set_yticks(range(len(rows)), rows)
    ax.invert_yaxis()
    ax.set_xlim(0, end * 1.02)
    ax.set_xlabel("time [s]")
    ax.set_title(title or f"{scn.name}: {run.status}, makespan {run.makespan}")
    handles = [Patch(facecolor=c, edgecolor="black", label=f) for f, c in known.items()]
    handles.append(Patch(facecolor="white", edgecolor="black", hatch="///",
                         label="formulated from a promise"))
    ax.legend(handles=handles, fontsize=6, loc="upper center", bbox_to_anchor=(0.5, -0.12),
              ncol=min(len(handles), 6))
    with warnings.catch_warnings():
        # tight_layout warns (and leaves the layout as it is) when long labels do not fit
        warnings.simplefilter("ignore", UserWarning)
        fig.tight_layout()
    try:
        fig.savefig(out, dpi=150)
    except OSError as exc:
        raise InputError(f"cannot write the timeline: {exc.strerror or exc}",
                         source=str(out)) from None
    finally:
        plt.close(fig)
    return out
