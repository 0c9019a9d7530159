"""The figures the commands write: axes scaled to their data, limits shown where in range, units on every axis."""

import numpy as np
from matplotlib.figure import Figure

from rise_arm.plots import _effort_axis


def _axis(tau, limit):
    ax = Figure().subplots()
    ax.plot(np.arange(tau.size), tau)
    ax.set_title("joint", loc="left")
    _effort_axis(ax, tau, limit, "N·m")
    return ax


def test_small_trace_is_scaled_to_its_data_and_names_the_far_limit():
    """A 0.075 N·m trace under a ±12 N·m limit gets its own scale, no limit line, and the limit in its title."""
    tau = 0.075 * np.sin(np.linspace(0.0, 6.0, 200))
    ax = _axis(tau, 12.0)
    low, high = ax.get_ylim()
    assert -0.09 < low < -0.07 and 0.07 < high < 0.09
    assert [line.get_label() for line in ax.lines] == ["τ"]
    assert ax.get_title(loc="left") == "joint: effort limit ±12 N·m off the axis (peak |τ| 0.62 % of it)"


def test_trace_near_its_limit_shows_the_limit_lines():
    """A trace reaching 90 % of its limit has both limit lines on its axis."""
    tau = 9.0 * np.sin(np.linspace(0.0, 6.0, 200))
    ax = _axis(tau, 10.0)
    low, high = ax.get_ylim()
    levels = sorted(line.get_ydata()[0] for line in ax.lines[1:])
    assert levels == [-10.0, 10.0] and low < -10.0 and high > 10.0 and ax.get_legend() is not None
    assert ax.get_title(loc="left") == "joint"


def test_one_sided_trace_near_its_limit_spans_both_limits():
    """A trace near +limit only brings the axis out to ±1.05 limit, so both lines are drawn on it."""
    tau = np.linspace(5.0, 9.5, 100)
    ax = _axis(tau, 10.0)
    assert ax.get_ylim() == (-10.5, 10.5)
    assert sorted(line.get_ydata()[0] for line in ax.lines[1:]) == [-10.0, 10.0]


def test_no_limit_no_line_no_note():
    """Without an effort limit the axis is the data's and the title is left alone."""
    ax = _axis(np.linspace(-1.0, 1.0, 50), np.inf)
    assert len(ax.lines) == 1 and ax.get_title(loc="left") == "joint"
