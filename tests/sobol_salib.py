"""An independent check of laservs' Sobol' indices with SALib.

usage: sobol_salib.py campaign DIR HORIZON_S   every index of DIR/summary.json recomputed by
                                               SALib from DIR/trials.parquet (pyarrow)
       sobol_salib.py ishigami N FILE          SALib's own Saltelli sample of the Ishigami
                                               function (N base samples), its outputs and
                                               indices written to FILE as JSON

In campaign mode, for each point and law, the outputs are read from the table in trial order,
which is SALib's order for a design without second order (A, AB_1, ..., AB_d, B per base
sample): success (failure == "none", as 0/1) and the settle time with a trial that did not
converge counted as HORIZON_S; then the difference of each pair of laws' outputs.
`SALib.analyze.sobol.analyze(..., calc_second_order=False)` must give every first-order and
total index of the summary to 1e-9, and an output whose A and B runs do not vary must be the
summary's `constant` (SALib returns 0 for it, with a warning). The bootstrap intervals are not
compared: SALib's use NumPy's generator and a normal approximation. Exits 1 on the first
difference, naming it.
"""

import json
import sys
import warnings

import numpy as np
import pyarrow.parquet as pq
from SALib.analyze import sobol
from SALib.sample import sobol as sobol_sample
from SALib.test_functions import Ishigami

warnings.simplefilter("ignore")
TOL = 1e-9


def fail(message):
    print(message, file=sys.stderr)
    sys.exit(1)


def salib_problem(names, bounds):
    # SALib 1.5.1 passes the names to pandas.unique, which pandas 3 accepts only as an array.
    return {"num_vars": len(names), "names": np.array(names, dtype=object), "bounds": bounds}


def check_output(where, y, d, names, got):
    a, b = y[0 :: d + 2], y[d + 1 :: d + 2]
    constant = np.ptp(np.r_[a, b]) == 0
    if constant:
        if got.get("undefined") != "constant":
            fail(f"{where}: A and B do not vary, the summary says {got}")
        return 0
    if got.get("undefined") is not None:
        fail(f"{where}: the summary says {got['undefined']}, the outputs vary")
    problem = salib_problem(names, [[0, 1]] * d)
    s = sobol.analyze(problem, y, calc_second_order=False, num_resamples=10, seed=1)
    entries = got["indices"]
    if [e["input"] for e in entries] != names:
        fail(f"{where}: inputs {[e['input'] for e in entries]} vs {names}")
    for i, e in enumerate(entries):
        for ours, theirs, what in [(e["first"], s["S1"][i], "S1"), (e["total"], s["ST"][i], "ST")]:
            if abs(ours - theirs) > TOL * max(1.0, abs(theirs)):
                fail(f"{where}: {what} of {names[i]}: laservs {ours!r}, SALib {theirs!r}")
    return 2 * d


def campaign(directory, horizon):
    summary = json.load(open(f"{directory}/summary.json"))
    design = summary["sobol"]
    names = [i["name"] for i in design["inputs"]]
    d = len(names)
    table = pq.read_table(f"{directory}/trials.parquet").to_pandas()
    compared = 0
    for p, point in enumerate(summary["points"]):
        rows = table[table["point"] == p]
        outputs = {}
        for law in summary["controllers"]:
            r = rows[rows["controller"] == law].sort_values("trial")
            if len(r) != design["runs_per_point"]:
                fail(f"point {p} {law}: {len(r)} runs, the design has {design['runs_per_point']}")
            ok = (r["failure"] == "none").to_numpy()
            settle = np.where(ok, r["settle_time_s"].to_numpy(), horizon)
            outputs[law] = (ok.astype(float), settle.astype(float))
            got = point["sobol"]["controllers"][law]
            compared += check_output(f"point {p} {law} success", outputs[law][0], d, names, got["success"])
            compared += check_output(f"point {p} {law} settle", outputs[law][1], d, names, got["settle_time_s"])
        for pair in point["sobol"]["differences"]:
            a, b = pair["a"], pair["b"]
            for k, what in [(0, "success"), (1, "settle_time_s")]:
                y = outputs[a][k] - outputs[b][k]
                compared += check_output(f"point {p} {a} - {b} {what}", y, d, names, pair[what])
    print(json.dumps({"compared": compared}))


def ishigami(n, path):
    problem = salib_problem(["x1", "x2", "x3"], [[-np.pi, np.pi]] * 3)
    x = sobol_sample.sample(problem, n, calc_second_order=False, seed=3)
    y = Ishigami.evaluate(x)
    s = sobol.analyze(problem, y, calc_second_order=False, num_resamples=10, seed=1)
    json.dump({"y": y.tolist(), "S1": s["S1"].tolist(), "ST": s["ST"].tolist()}, open(path, "w"))


if __name__ == "__main__":
    if sys.argv[1] == "campaign":
        campaign(sys.argv[2], float(sys.argv[3]))
    elif sys.argv[1] == "ishigami":
        ishigami(int(sys.argv[2]), sys.argv[3])
    else:
        fail(__doc__)
