"""One style for every figure of the project (the campaign's, the optimiser's
top view, the vision map): fonts, colours, line styles and markers, legends,
plurals and saving.

Colours come from the Okabe-Ito palette (told apart by colour-blind readers);
every series also has its own line style and marker, so that curves stay apart
in grey-scale print, and markers are hollow and see-through so that coinciding
curves still show each other's.  Legends go outside the axes (right or below), where they
cover no data.  Importing this module does not import matplotlib.
"""

from __future__ import annotations

from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator

#: Colour-blind safe colours (Okabe & Ito 2008, Tol 2021) for the series that are
#: not a method: without yellow (too light on white) and without the methods'
#: black, green and purple.
PALETTE = ["#0072B2", "#E69F00", "#D55E00", "#56B4E9", "#882255", "#44AA99", "#332288", "#999999"]
LINESTYLES = [":", "-.", (0, (5, 1.5)), (0, (3, 1, 1, 1, 1, 1)), (0, (1, 1)), (0, (8, 2)), "--", "-"]
#: The others' markers: none of the methods' (o, s, ^), so no offset looks like a method.
MARKERS = ["v", "D", "P", "X", "<", ">", "h", "d", "p"]
HATCHES = ["..", "xx", "\\\\\\", "--", "++", "oo", "||", "**", "OO"]

#: The methods' positions stand out from the offsets, as in the paper.
LABELS = {"optimal": "VTOPA", "vtopa-airtime": "VTOPA, airtime model", "rltopa": "RLTOPA",
          "vtopa-multi": "VTOPA, several UAVs"}
METHODS = {
    "optimal": {"color": "black", "linewidth": 2.4, "linestyle": "-", "marker": "o", "zorder": 5},
    "vtopa-airtime": {"color": "#009E73", "linewidth": 2.2, "linestyle": (0, (6, 2)), "marker": "s",
                      "zorder": 5},
    "rltopa": {"color": "#CC79A7", "linewidth": 2.0, "linestyle": "--", "marker": "^", "zorder": 4},
    "vtopa-multi": {"color": "#0072B2", "linewidth": 2.2, "linestyle": (0, (2, 1)), "marker": "*",
                    "zorder": 5},
}
METHOD_BARS = {"optimal": {"color": "0.15", "hatch": ""},
               "vtopa-airtime": {"color": "#009E73", "hatch": "\\\\"},
               "rltopa": {"color": "#CC79A7", "hatch": "//"},
               "vtopa-multi": {"color": "#0072B2", "hatch": "++"}}
#: LoS / NLoS everywhere: colour, marker and line style, so that both survive grey scale.
LOS = {"color": "#1b7837", "marker": "o", "linestyle": "-"}
NLOS = {"color": "#b2182b", "marker": "s", "linestyle": "--"}

RC = {"font.size": 9, "axes.titlesize": 10, "axes.labelsize": 9, "legend.fontsize": 8,
      "legend.title_fontsize": 8, "xtick.labelsize": 8, "ytick.labelsize": 8,
      "axes.grid": True, "grid.alpha": 0.3, "lines.markersize": 5, "savefig.dpi": 150,
      "savefig.bbox": "tight", "pdf.fonttype": 42, "ps.fonttype": 42}


def pyplot():
    """matplotlib.pyplot on the Agg backend (no display needed), with :data:`RC` applied."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    plt.rcParams.update(RC)
    return plt


@contextmanager
def style() -> Iterator[Any]:
    """pyplot with the project's rcParams for the figures made inside the block."""
    plt = pyplot()
    with plt.rc_context(RC):
        yield plt


def plural(n: int | float, word: str, words: str | None = None) -> str:
    """'1 run', '2 runs' (``words`` for an irregular plural)."""
    n_shown = int(n) if float(n).is_integer() else n
    return f"{n_shown} {word if n_shown == 1 else (words or word + 's')}"


def label(position: str) -> str:
    """A position's name in figures: the method's name, or the position itself."""
    return LABELS.get(position, position)


def line_style(position: str, index: int, marker_every: Any = None) -> dict[str, Any]:
    """Colour, line style and hollow marker of a series: a method's own, else
    the ``index``-th of the palette (the three cycle with different periods so
    that no two of the first 8 x 9 series share all three)."""
    if position in METHODS:
        style = dict(METHODS[position])
    else:
        style = {"color": PALETTE[index % len(PALETTE)], "linewidth": 1.5,
                 "linestyle": LINESTYLES[index % len(LINESTYLES)], "marker": MARKERS[index % len(MARKERS)],
                 "zorder": 3}
    # Hollow, see-through markers: one drawn over another of the same place shows both.
    style.update(markerfacecolor="none", markeredgewidth=1.3, markersize=6)
    if marker_every is not None:
        style["markevery"] = marker_every
    return style


def bar_style(position: str, index: int) -> dict[str, Any]:
    """Fill colour and hatch of a bar series (hatches tell bars apart in grey scale)."""
    if position in METHOD_BARS:
        base = METHOD_BARS[position]
        return {"color": base["color"], "hatch": base["hatch"],
                "edgecolor": "white" if position == "optimal" else "black", "linewidth": 0.6}
    return {"color": PALETTE[index % len(PALETTE)], "hatch": HATCHES[index % len(HATCHES)],
            "edgecolor": "black", "linewidth": 0.6}


def legend_right(ax: Any, title: str | None = None, **kw: Any) -> Any:
    """A legend right of the axes, where it covers no data."""
    return ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, title=title,
                     frameon=False, **kw)


def legend_below(ax: Any, ncol: int = 3, **kw: Any) -> Any:
    """A legend under the axes (under the x label), where it covers no data."""
    return ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=ncol, frameon=False, **kw)


def scale_bar(ax: Any, length_m: float | None = None, where: str = "lower right") -> float:
    """A scale bar of ``length_m`` (default: a round fifth of the x span) in data
    units of metres; returns its length."""
    from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar
    x0, x1 = ax.get_xlim()
    if length_m is None:
        span = abs(x1 - x0) / 5.0
        length_m = max(v for v in (1, 2, 5, 10, 20, 25, 50, 100, 200, 500, 1000) if v <= max(span, 1))
    bar = AnchoredSizeBar(ax.transData, length_m, f"{length_m:g} m", where, pad=0.5, sep=3,
                          frameon=True, size_vertical=abs(ax.get_ylim()[1] - ax.get_ylim()[0]) / 150)
    bar.patch.set_alpha(0.8)
    ax.add_artist(bar)
    return float(length_m)


def save(fig: Any, out: Path, formats: tuple[str, ...] = (".png", ".pdf")) -> list[Path]:
    """Save ``fig`` as ``out`` + each suffix (names may hold dots: A-x0.25) and close it."""
    plt = pyplot()
    paths = []
    for suffix in formats:
        path = Path(out).with_name(Path(out).name + suffix)
        fig.savefig(path)
        paths.append(path)
    plt.close(fig)
    return paths
