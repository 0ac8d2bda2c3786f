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
    labels = [" ".join(f"{k}={v}" for k, v in r["point"].items()) for r in records]
    width = min(60.0, max(6.0, 0.35 * len(records) + 2))
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(width, 2.5 + 0.4 * len(props) + 2.5),
                                      sharex=True, gridspec_kw={"height_ratios": [1, 1]})
    for y, p in enumerate(props):
        colours = [COLOURS[r["verdicts"][p]["status"]] for r in records]
        top.scatter(range(len(records)), [y] * len(records), c=colours, marker="s", s=120)
    top.set_yticks(range(len(props)), props)
    top.set_ylim(-0.5, len(props) - 0.5)
    top.legend(handles=[Patch(color=c, label=LABELS[s]) for s, c in COLOURS.items()],
               loc="upper center", bbox_to_anchor=(0.5, 1.35), ncol=4, fontsize="small")
    bottom.bar(range(len(records)), [r["seconds"] for r in records], color="#4575b4")
    bottom.set_ylabel("seconds per check")
    bottom.set_xticks(range(len(records)), labels, rotation=90, fontsize="small")
    fig.tight_layout()
    out = Path(path)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fig.savefig(out, dpi=80)
    plt.close(fig)
    return out


__all__ = ["draw_sweep"]
