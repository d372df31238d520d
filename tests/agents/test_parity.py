"""Outcome parity with the reference (tests/data/reference_outcomes.json), rules.md §11."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pomrl.agents.match import play_games, summarize

CATEGORIES = ("win", "loss", "tie_double_death", "tie_timeout")
PAIRINGS = {
    "simple_vs_static": ("simple", "static"),
    "simple_vs_random": ("simple", "random"),
    "simple_vs_simple": ("simple", "simple"),
    "random_vs_static": ("random", "static"),
}
FAMILY_ALPHA = 0.05
ALPHA = FAMILY_ALPHA / len(PAIRINGS)  # Bonferroni: 0.0125 per pairing
PERMUTATIONS = 20_000
SEED = 2019


def _chi2(table):
    """Pearson's chi-square statistic of a 2 x K table (columns with no counts dropped)."""
    table = table[:, table.sum(axis=0) > 0]
    expected = table.sum(axis=1, keepdims=True) * table.sum(axis=0, keepdims=True) / table.sum()
    return float(((table - expected) ** 2 / expected).sum())


def permutation_chi2_pvalue(ours, ref, n_perm=PERMUTATIONS, seed=0):
    """Two-sample test of equal outcome distributions: Pearson chi-square on the 2 x K table of category
    counts, its p-value from ``n_perm`` random relabellings of the pooled games (exact in the small counts
    where the chi-square approximation fails). Returns (statistic, p)."""
    ours, ref = np.asarray(ours), np.asarray(ref)
    obs = _chi2(np.stack([ours, ref]).astype(float))
    labels = np.repeat(np.arange(len(ours)), ours + ref)
    n1 = int(ours.sum())
    perm = np.random.default_rng(seed).permuted(np.tile(labels, (n_perm, 1)), axis=1)
    k = len(ours)
    a = np.stack([(perm[:, :n1] == c).sum(axis=1) for c in range(k)], axis=1).astype(float)
    b = np.stack([(perm[:, n1:] == c).sum(axis=1) for c in range(k)], axis=1).astype(float)
    tot = a + b
    keep = tot > 0
    ra, rb = a.sum(axis=1, keepdims=True), b.sum(axis=1, keepdims=True)
    n = ra + rb
    ea, eb = ra * tot / n, rb * tot / n
    with np.errstate(divide="ignore", invalid="ignore"):
        stat = np.where(keep, (a - ea) ** 2 / ea + (b - eb) ** 2 / eb, 0.0).sum(axis=1)
    p = (1 + int((stat >= obs - 1e-9).sum())) / (1 + n_perm)
    return obs, p


def test_permutation_test_detects_a_real_difference():
    _, p_same = permutation_chi2_pvalue([158, 22, 20, 0], [160, 24, 16, 0])
    _, p_diff = permutation_chi2_pvalue([120, 60, 20, 0], [158, 22, 20, 0])
    assert p_same > 0.3 and p_diff < 0.001


@pytest.mark.slow
@pytest.mark.parametrize("name", list(PAIRINGS))
def test_outcome_parity_with_reference(name, data_dir):
    """200 seeded games (seed 2019, reference start positions and tie mode, first-named agent as agent 0 in
    even games and agent 1 in odd ones) against the reference's 200 games of the same pairing.

    Test: Pearson chi-square of homogeneity on the 2 x 4 table of (win, loss, tie by double death, tie by
    timeout) counts, p-value by 20,000 permutations of the pooled 400 games; the pairing fails if
    p < 0.0125 (family-wise 5% over the 4 pairings, Bonferroni). Secondary check on the mean game length
    (the reference file records only its mean): z = (ours - reference) / (our sd * sqrt(2 / 200)) must satisfy
    |z| <= 3.5 (looser than 2.5 because the reference's own sampling error is shared by every seed).
    """
    ref = json.loads((data_dir / "reference_outcomes.json").read_text())[name]["outcomes_for_first"]
    ref_counts = [int(ref.get(c, 0)) for c in CATEGORIES]
    ref_len = json.loads((data_dir / "reference_outcomes.json").read_text())[name]["mean_len"]
    games = play_games(*PAIRINGS[name], 200, seed=SEED, start_mode="reference", tie_mode="reference")
    res = summarize(games)
    ours = [res[c] for c in CATEGORIES]
    stat, p = permutation_chi2_pvalue(ours, ref_counts)
    z = (res["mean_len"] - ref_len) / (games["length"].std(ddof=1) * np.sqrt(2 / 200))
    print(
        f"{name}: ours {ours} vs reference {ref_counts}: chi2 {stat:.2f} p {p:.3f}; mean length "
        f"{res['mean_len']:.1f} vs {ref_len:.1f} (z {z:+.2f})"
    )
    assert p >= ALPHA, (name, ours, ref_counts, p)
    assert abs(z) <= 3.5, (name, res["mean_len"], ref_len, z)
