"""Recomputes `laservs compare A B --json FILE` from the two trial tables with statsmodels,
scipy and numpy, independently of laservs: per sweep point and law, the paired counts, the
exact McNemar p (statsmodels' `mcnemar(exact=True)`), the Wilcoxon signed-rank p of the
settle-time and final-error changes B - A over the trials both converged (scipy's `wilcoxon`,
exact for at most 25 differences without ties, else the normal approximation with continuity
correction, as laservs documents), the Hodges-Lehmann shift (the median of every Walsh
average, computed with numpy), and Holm's adjustment of each test over every point and law
(statsmodels' `multipletests`). Usage: compare_scipy.py DIR_A DIR_B COMPARISON.json; exits 1
on the first difference.
"""

import json
import sys

import numpy as np
import pyarrow.parquet as pq
from scipy.stats import wilcoxon
from statsmodels.stats.contingency_tables import mcnemar
from statsmodels.stats.multitest import multipletests

REL = 1e-9


def fail(message):
    print(message, file=sys.stderr)
    sys.exit(1)


def close(a, b):
    if a is None or b is None:
        return a is None and b is None
    return abs(a - b) <= REL * max(abs(b), 1e-300) + 1e-300


def table(directory):
    return pq.read_table(f"{directory}/trials.parquet").to_pandas()


def rows(t, point, law):
    r = t[(t["point"] == point) & (t["controller"] == law)].sort_values("trial")
    return r.reset_index(drop=True)


def wilcoxon_p(d):
    nonzero = d[d != 0]
    if len(nonzero) == 0:
        return None
    ties = len(np.unique(np.abs(nonzero))) < len(nonzero)
    exact = len(nonzero) <= 25 and not ties
    return float(wilcoxon(d, zero_method="wilcox", correction=not exact,
                          method="exact" if exact else "approx").pvalue)


def hodges_lehmann(d):
    if len(d) == 0:
        return None
    i, j = np.triu_indices(len(d))
    return float(np.median((d[i] + d[j]) / 2.0))


def check_metric(where, got, a, b, both, column):
    d = (b[column] - a[column]).to_numpy(dtype=float)[both]
    d = d[np.isfinite(d)]
    if got["n"] != len(d):
        fail(f"{where} {column}: n {got['n']} vs {len(d)}")
    if not close(got["shift"], hodges_lehmann(d)):
        fail(f"{where} {column}: shift {got['shift']!r} vs numpy {hodges_lehmann(d)!r}")
    if not close(got["wilcoxon_p"], wilcoxon_p(d)):
        fail(f"{where} {column}: wilcoxon_p {got['wilcoxon_p']!r} vs scipy {wilcoxon_p(d)!r}")


def check_holm(changes, get, family):
    ps = [get(c) for c in changes]
    defined = [i for i, p in enumerate(ps) if p[0] is not None]
    if not defined:
        return
    want = multipletests([ps[i][0] for i in defined], method="holm")[1]
    for i, w in zip(defined, want):
        if not close(ps[i][1], float(w)):
            fail(f"{family}: Holm p {ps[i][1]!r} vs statsmodels {w!r}")


def main():
    dir_a, dir_b, path = sys.argv[1:4]
    comparison = json.load(open(path))
    ta, tb = table(dir_a), table(dir_b)
    changes = []
    for point in comparison["points"]:
        for c in point["laws"]:
            where = f"point {point['point']} {c['law']}"
            a, b = rows(ta, point["point"], c["law"]), rows(tb, point["point"], c["law"])
            ca, cb = a["converged"].to_numpy(bool), b["converged"].to_numpy(bool)
            counts = {"both": ca & cb, "only_a": ca & ~cb, "only_b": ~ca & cb, "neither": ~ca & ~cb}
            for k, v in counts.items():
                if c[k] != int(v.sum()):
                    fail(f"{where}: {k} {c[k]} vs {int(v.sum())}")
            m = mcnemar([[c["both"], c["only_a"]], [c["only_b"], c["neither"]]], exact=True)
            if not close(c["mcnemar_p"], float(m.pvalue)):
                fail(f"{where}: mcnemar_p {c['mcnemar_p']!r} vs statsmodels {m.pvalue!r}")
            check_metric(where, c["settle_time_s"], a, b, ca & cb, "settle_time_s")
            check_metric(where, c["final_error_px"], a, b, ca & cb, "final_error_px")
            changes.append(c)
    check_holm(changes, lambda c: (c["mcnemar_p"], c["mcnemar_p_holm"]), "McNemar")
    for m in ["settle_time_s", "final_error_px"]:
        check_holm(changes, lambda c: (c[m]["wilcoxon_p"], c[m]["wilcoxon_p_holm"]), m)
    print(json.dumps({"laws": len(changes)}))


main()
