"""A sweep's draws from a list of values (runtime/sweep/runner.py, ``Sweep.columns``): every value of
the list, the last one included, is drawn with its share; the grid is the full product. The
references are counts: a Latin hypercube of n samples puts exactly one sample in each [i/n, (i+1)/n),
so n = 3 m samples over three values draw each exactly m times; uniform draws hit each value with
probability 1/3 (binomial bounds at 6 sigma)."""
from __future__ import annotations

import sys
from collections import Counter
from pathlib import Path

import numpy as np

from fopid.runtime.sweep.runner import Sweep, pass_rate_curve

sys.path.insert(0, str(Path(__file__).parent))
from sweep_files import base_config, sweep_file  # noqa: E402

VALUES = "[0.2, 0.3, 0.4]"


def column(tmp_path, method, samples):
    base_config(tmp_path)
    body = f'method = "{method}"\nsamples = {samples}\nseed = 2\n[[sweep.vary]]\npath = "plant.m3"\nvalues = {VALUES}\n'
    return Sweep(sweep_file(tmp_path, body)).columns[0]


def test_latin_hypercube_draws_each_value_of_the_list_equally_often(tmp_path):
    assert Counter(column(tmp_path, "lhs", 30)) == {0.2: 10, 0.3: 10, 0.4: 10}


def test_uniform_draws_reach_the_last_value_with_its_share(tmp_path):
    n = 3000
    counts = Counter(column(tmp_path, "random", n))
    assert set(counts) == {0.2, 0.3, 0.4}
    sd = (n * (1 / 3) * (2 / 3)) ** 0.5
    assert all(abs(c - n / 3) < 6 * sd for c in counts.values()), counts


def test_a_grid_runs_every_combination_including_both_lists_last_values(tmp_path):
    base_config(tmp_path)
    body = ('method = "grid"\n[[sweep.vary]]\npath = "plant.m3"\nvalues = [0.2, 0.4]\n'
            '[[sweep.vary]]\npath = "plant.K_A"\nvalues = [7.0, 8.0, 9.0]\n')
    sw = Sweep(sweep_file(tmp_path, body))
    assert sorted(zip(*sw.columns)) == [(a, b) for a in (0.2, 0.4) for b in (7.0, 8.0, 9.0)]


def test_the_pass_rate_curves_last_decile_holds_the_largest_value():
    x = np.arange(100.0)
    ok = x < 99                       # only the largest value fails
    edges, rate = pass_rate_curve(x, ok)
    assert edges[-1] == 99.0 and rate.size == edges.size - 1
    assert rate[-1] == 0.9 and np.all(rate[:-1] == 1.0)   # 9 of the last 10 values pass
