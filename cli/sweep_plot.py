"""The picture of a sweep: the verdict of each property at each point, and seconds per check."""
from __future__ import annotations

import warnings
from pathlib import Path

COLOURS = {"proved": "#1a9850", "no counterexample up to depth": "#a6d96a",
           "violated": "#d73027", "unknown": "#bdbdbd"}
LABELS = {"proved": "proved", "no counterexample up to depth": "no cex up to depth",
          "violated": "violated", "unknown": "unknown"}


def draw_sweep(records: list[dict], props: list[str], path: str | Path) -> Path:
    """Write a PNG: top, one row per property and one column per point, coloured by status;
    bottom, the seconds each point's check took."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch
    names = list(records[0]["point"]) if records else []
    if len(names) == 1:   # one parameter: its values on the axis, its name below
        labels = [str(r["point"][names[0]]) for r in records]
    else:
        labels = [" ".join(f"{k}={v}" for k, v in r["point"].items()) for r in records]
    width = min(60.0, max(8.0, 0.45 * len(records) + 0.09 * max(map(len, props), default=0) + 3))
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(width, 3.0 + 0.4 * len(props) + 2.5),
                                      sharex=True, gridspec_kw={"height_ratios": [1, 1]})
    for y, p in enumerate(props):
        colours = [COLOURS[r["verdicts"][p]["status"]] for r in records]
        top.scatter(range(len(records)), [y] * len(records), c=colours, marker="s", s=140)
        for x, r in enumerate(records):   # the depth of each violation, on its square
            v = r["verdicts"][p]
            if v["status"] == "violated" and v.get("depth") is not None:
                top.annotate(str(v["depth"]), (x, y), textcoords="offset points", xytext=(0, 9),
                             ha="center", fontsize="x-small")
    top.set_yticks(range(len(props)), props)
    top.set_ylim(-0.6, len(props) - 0.3)
    top.set_title("verdict per point (violations: depth of the replayed trace)", fontsize="small")
    fig.legend(handles=[Patch(color=c, label=LABELS[s]) for s, c in COLOURS.items()],
               loc="upper center", ncol=4, fontsize="small")
    bottom.bar(range(len(records)), [r["seconds"] for r in records], color="#4575b4")
    bottom.set_ylabel("seconds per check")
    bottom.set_xticks(range(len(records)), labels, rotation=0 if len(names) == 1 else 90,
                      fontsize="small")
    if len(names) == 1:
        bottom.set_xlabel(names[0])
    fig.tight_layout(rect=(0, 0, 1, 0.93))
    out = Path(path)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fig.savefig(out, dpi=80, bbox_inches="tight")
    plt.close(fig)
    return out


__all__ = ["draw_sweep"]
