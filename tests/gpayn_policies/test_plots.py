"""Plot styling: a method keeps its colour across panels whichever methods a pair ran."""

import matplotlib.pyplot as plt

from gpayn_policies.methods import available
from gpayn_policies.plots import comparison, method_style


def test_each_method_has_its_own_style_and_gpayn_leads():
    styles = [method_style(n) for n in available()]
    assert len(set(styles)) == len(styles)
    assert method_style("gpayn") == ("C0", "o")
    assert method_style("not_a_method") not in styles  # an unknown name does not take a built-in's style


def _results(names):
    curve = {"steps": [10, 20], "success": [0.1, 0.4]}
    return {"methods": {n: {"seeds": {"0": curve}} for n in names}, "demo_success": 0.5}


def test_colour_follows_the_name_not_the_order():
    colours = []
    for names in (["gpayn", "awac"], ["awac", "sac", "gpayn"]):
        fig, ax = plt.subplots()
        comparison(_results(names), None, "t", ax=ax)
        colours.append({line.get_label().split()[0]: line.get_color() for line in ax.get_lines()})
        legend = ax.get_legend()
        assert legend.get_bbox_to_anchor().x0 > ax.bbox.x1 - 1  # the legend is outside the axes, right of them
        plt.close(fig)
    assert colours[0]["gpayn"] == colours[1]["gpayn"] and colours[0]["awac"] == colours[1]["awac"]
    assert colours[0]["gpayn"] != colours[0]["awac"]


def test_variants_of_one_figure_never_share_a_style():
    variants = tuple(sorted(["gpayn_proprio", "gpayn_df50", "gpayn_n3", "gpayn_ln"]))
    styles = [method_style(n, variants) for n in variants] + [method_style(n) for n in available()]
    assert len(set(styles)) == len(styles)
