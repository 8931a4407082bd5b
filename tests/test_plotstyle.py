"""Figures fit for a paper, checked on the figures themselves (matplotlib's
artists and the rendered pixels): series told apart without colour, legends
off the data, plurals, what the axes measure, the optimiser's top view drawing
what its legend lists, the vision map with y up and a scale bar."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from harness import figures, plotstyle
from optimizer import place
from scenes import load_cases, load_scene
from simkit import REPO

plt = plotstyle.pyplot()
PORTO = REPO / "results" / "paper-porto"


@pytest.fixture(scope="module")
def porto_a():
    runs = pd.read_csv(PORTO / "tables" / "runs.csv")
    ues = pd.read_csv(PORTO / "tables" / "ues.csv")
    return runs[runs["workload"] == "A"], ues[ues["workload"] == "A"]


def series(ax) -> list:
    return [ln for ln in ax.get_lines() if not ln.get_label().startswith("_")]


def overlaps_data(fig, legend, ax) -> bool:
    fig.canvas.draw()
    box = legend.get_window_extent()
    return box.overlaps(ax.get_window_extent())


def test_no_two_curves_differ_by_colour_only(porto_a):
    runs, ues = porto_a
    figs = dict(figures.campaign_figure_objects(runs, ues))
    try:
        for stem in ("porto-block-A-throughput-ccdf", "porto-block-A-delay-cdf"):
            ax = figs[stem].axes[0]
            lines = series(ax)
            assert len(lines) == runs["position"].nunique() == 13
            dashes = [str(ln._unscaled_dash_pattern) for ln in lines]   # the drawn dash sequence
            assert len(set(zip(dashes, (ln.get_marker() for ln in lines)))) == len(lines), stem
            methods = {ln.get_marker() for ln in lines[:3]}
            assert len(methods) == 3 and not methods & {ln.get_marker() for ln in lines[3:]}, stem
            assert all(ln.get_marker() not in (None, "None", "") for ln in lines)
            assert all(ln.get_markerfacecolor() == "none" for ln in lines)  # see-through markers
    finally:
        for fig in figs.values():
            plt.close(fig)


def test_coinciding_curves_both_show_their_markers(porto_a):
    """When two methods' positions coincide (VTOPA's and VTOPA-airtime's can: they
    did in case A before 2026-12-16), their curves are the same: both curves'
    markers must be visible in the rendered image, not one hiding the other.
    The coincidence is made here from VTOPA's runs, whatever the committed
    campaign's positions are."""
    runs, _ = porto_a
    optimal = runs[runs["position"] == "optimal"]
    same = pd.concat([optimal, optimal.assign(position="vtopa-airtime")], ignore_index=True)
    assert same.groupby("position")["throughput_mbps"].apply(lambda v: tuple(sorted(v))).nunique() == 1
    fig = figures._plot(same, "throughput_mbps", True, "aggregate throughput per run (Mbit/s)", "t", "t")
    ax = fig.axes[0]
    fig.canvas.draw()
    image = np.asarray(fig.canvas.buffer_rgba())[..., :3].astype(int)
    x, y = ax.transData.transform((sorted(same["throughput_mbps"])[0], 0.5))
    row, col = image.shape[0] - int(round(y)), int(round(x))
    patch = image[row - 9:row + 10, col - 9:col + 10]
    vtopa_black = (patch.sum(axis=2) < 120).sum()
    airtime_green = ((patch[..., 1] > 120) & (patch[..., 0] < 60) & (patch[..., 2] > 90)).sum()
    plt.close(fig)
    assert vtopa_black > 5 and airtime_green > 5


def test_curves_stay_apart_in_grey_scale(porto_a):
    """In a grey-scale rendering each legend entry still differs from every other
    one (line style or marker shape: pixels, not colours)."""
    runs, _ = porto_a
    fig = figures._plot(runs, "throughput_mbps", True, "aggregate throughput per run (Mbit/s)", "t", "t")
    legend = fig.axes[0].get_legend()
    fig.canvas.draw()
    grey = np.asarray(fig.canvas.buffer_rgba())[..., :3].mean(axis=2)
    glyphs = []
    renderer = fig.canvas.get_renderer()
    for handle in legend.legend_handles:   # the same-size crop around each legend line
        box = handle.get_window_extent(renderer)
        row, col = grey.shape[0] - int(round((box.y0 + box.y1) / 2)), int(round(box.x0))
        glyphs.append(grey[row - 7:row + 8, col - 2:col + 34] < 200)
    plt.close(fig)
    assert len(glyphs) == 13 and all(g.any() for g in glyphs)
    for i in range(len(glyphs)):
        for j in range(i + 1, len(glyphs)):
            assert (glyphs[i] != glyphs[j]).sum() > 4, (i, j)


def test_legends_cover_no_data_and_titles_say_runs_right(porto_a):
    runs, ues = porto_a
    one = runs[runs["run"] == 1]
    figs = dict(figures.campaign_figure_objects(one, ues[ues["run"] == 1]))
    try:
        assert set(figs) == {f"porto-block-A-{k}" for k in ("throughput-ccdf", "delay-cdf", "service", "per-ue")}
        for stem, fig in figs.items():
            title = fig.axes[0].get_title() or fig._suptitle.get_text()
            assert "1 run per position" in title and "1 runs" not in title, stem
            for ax in fig.axes:
                if ax.get_legend() is not None:
                    assert not overlaps_data(fig, ax.get_legend(), ax), stem
        assert figs["porto-block-A-delay-cdf"].axes[0].get_xlabel() == "mean delay per run (ms)"
        assert "per run" in figs["porto-block-A-throughput-ccdf"].axes[0].get_xlabel()
        assert "fraction of runs" in figs["porto-block-A-delay-cdf"].axes[0].get_ylabel()
    finally:
        for fig in figs.values():
            plt.close(fig)
    assert plotstyle.plural(1, "run") == "1 run" and plotstyle.plural(2, "run") == "2 runs"


def test_the_load_sweep_legend_is_outside_the_axes():
    runs = pd.read_csv(PORTO / "tables" / "runs.csv")
    offsets = {"optimal": ["left", "right", "front", "back", "up"]}
    (stem, fig), = list(figures.load_sweep_figure_objects(runs, offsets))
    fig.canvas.draw()
    legend = fig.legends[0]
    assert not any(legend.get_window_extent().overlaps(ax.get_window_extent()) for ax in fig.axes)
    assert "2 runs per point" in fig._suptitle.get_text()
    plt.close(fig)


@pytest.mark.parametrize("case", ["A", "C"])
def test_the_optimisers_top_view_draws_what_its_legend_lists(case):
    from optimizer.plotting import placement_figure

    scene = load_scene(REPO / "scenes" / "porto.json")
    demands = load_cases(REPO / "scenes" / "cases.json", scene)[case].demands_mbps
    placement = place(scene, demands)
    placement.extra["case"] = case
    fig = placement_figure(scene, placement)
    ax = fig.axes[0]
    texts = [t.get_text() for t in ax.get_legend().get_texts()]
    footprints = next(t for t in texts if t.startswith("sphere footprints"))
    circles = [p for p in ax.patches if type(p).__name__ == "Circle"]
    drawn = int(footprints.split(": ")[1].split(" drawn")[0]) if " drawn" in footprints else 0
    assert len(circles) >= drawn
    z = placement.position[2]
    reaching = sum(1 for u in placement.ues
                   if u["d_max_m"] ** 2 - (z - next(s for s in scene.ues if s.id == u["id"]).position[2]) ** 2 > 0)
    assert len(circles) == reaching
    pa = next(t for t in texts if t.startswith("P_a"))
    if pa.endswith("(shaded)"):
        assert ax.collections, "a P_a contour"
    elif pa.endswith("the whole venue"):
        assert any(type(p).__name__ == "Rectangle" and p.get_linestyle() == "--" for p in ax.patches)
    assert all(t.get_text().endswith("Mbit/s") for t in ax.texts if t.get_text().startswith("UE"))
    assert ax.get_xlabel() == "x (m)" and ax.get_ylabel() == "y (m)"
    assert ax.get_ylim()[0] < ax.get_ylim()[1]
    plt.close(fig)


def test_the_vision_map_has_y_up_and_a_scale_bar():
    from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar

    from vision.annotate import map_figure

    scene = json.loads((REPO / "scenes" / "porto.json").read_text())
    fig = map_figure(type("Extraction", (), {"scene": scene})())
    ax = fig.axes[0]
    assert ax.get_ylim() == tuple(map(float, scene["venue"]["y"]))     # increasing upwards
    bars = [a for a in ax.artists if isinstance(a, AnchoredSizeBar)]
    assert len(bars) == 1 and bars[0].txt_label.get_text() == "20 m"
    plt.close(fig)
