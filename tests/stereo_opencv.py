"""laservs's optimal stereo correction against OpenCV.

    stereo_opencv.py CASES.json

CASES.json is a list of cases, each {"name", "scenario" (the `scenario` of `replay --json`),
"measured": [[u0, v0, u1, v1], ...], "corrected": [[u0, v0, u1, v1], ...]} as the Rust test
writes it. F01 is built here from the believed cameras of the scenario (`estimate.cameras`: K,
R with the camera axes as columns, C), not by laservs, as docs/model.md defines it:

    F01 = K1^-T [t]x R K0^-1,  R = R1^T R0,  t = R1^T (C0 - C1),  m1^T F01 m0 = 0

and the measured pairs are handed to

    cv2.correctMatches(F01, m0, m1)      (1 x N x 2 float64 arrays)

whose pairs must equal laservs's to 1e-6 px. Where a correction is long (50-60 px: pairs 60 px
off under perturbed beliefs) the cost is flat along the constraint, and two f64 computations of
the minimum differ by up to 1.7e-6 of its length (1e-4 px) with costs that differ in the 16th
digit: such a pair (within 1e-6 px + 3e-6 of the correction's length) passes if both pairs satisfy the constraint to 1e-9 px and laservs's cost is
not larger than OpenCV's beyond 1e-14 relative (in 220 of 225 such pairs it is smaller: OpenCV
polishes its roots less); these pairs are counted as `flat`. The scenario's own F01
(`stereo.F`) must equal this one up to scale and sign to 1e-9.

Prints {"compared": N, "worst_px": ..., "flat": N} and exits 1 naming the first disagreement.
"""

import json
import sys

import cv2
import numpy as np

PX_TOL = 1e-6
# Of the correction's length: where the cost is flat, the two computations differ by up to
# 1.7e-6 of it (1e-4 px for a 60 px correction).
LOOSE_REL_TOL = 3e-6


def on_constraint(f, x):
    """The distance (px, first order) of the pair x = (u0, v0, u1, v1) from m1^T F m0 = 0."""
    a = np.array([x[0], x[1], 1.0])
    b = np.array([x[2], x[3], 1.0])
    g = np.concatenate([(f.T @ b)[:2], (f @ a)[:2]])
    return abs(b @ f @ a) / np.linalg.norm(g)


def cross_matrix(t):
    return np.array([[0.0, -t[2], t[1]], [t[2], 0.0, -t[0]], [-t[1], t[0], 0.0]])


def f01(scenario):
    cams = scenario["estimate"]["cameras"]
    k0, r0, c0 = (np.array(cams[0][x], dtype=np.float64) for x in ("K", "R", "C"))
    k1, r1, c1 = (np.array(cams[1][x], dtype=np.float64) for x in ("K", "R", "C"))
    r = r1.T @ r0
    t = r1.T @ (c0 - c1)
    f = np.linalg.inv(k1).T @ cross_matrix(t) @ r @ np.linalg.inv(k0)
    return f / np.linalg.norm(f)


def main():
    cases = json.load(open(sys.argv[1]))
    compared = 0
    flat = 0
    worst = 0.0
    for case in cases:
        f = f01(case["scenario"])
        own = np.array(case["scenario"]["stereo"]["F"], dtype=np.float64)
        own = own / np.linalg.norm(own)
        if np.sum(own * f) < 0:
            own = -own
        if np.max(np.abs(own - f)) > 1e-9:
            print(f"{case['name']}: the scenario's F01 is not the cameras' one", file=sys.stderr)
            sys.exit(1)
        measured = np.array(case["measured"], dtype=np.float64)
        corrected = np.array(case["corrected"], dtype=np.float64)
        m0 = measured[:, 0:2].reshape(1, -1, 2)
        m1 = measured[:, 2:4].reshape(1, -1, 2)
        n0, n1 = cv2.correctMatches(f, m0, m1)
        ours = np.concatenate([n0.reshape(-1, 2), n1.reshape(-1, 2)], axis=1)
        diff = np.abs(ours - corrected)
        for i, row in enumerate(diff):
            compared += 1
            worst = max(worst, float(np.max(row)))
            length = np.linalg.norm(corrected[i] - measured[i])
            if np.max(row) > PX_TOL and np.max(row) <= PX_TOL + LOOSE_REL_TOL * length:
                cost = lambda x: float(np.sum((x - measured[i]) ** 2))
                if (
                    on_constraint(f, ours[i]) < 1e-9
                    and on_constraint(f, corrected[i]) < 1e-9
                    and cost(corrected[i]) <= cost(ours[i]) * (1 + 1e-14)
                ):
                    flat += 1
                    continue
            if np.max(row) > PX_TOL:
                print(
                    f"{case['name']}, pair {i}: measured {measured[i].tolist()}, "
                    f"OpenCV {ours[i].tolist()}, laservs {corrected[i].tolist()}",
                    file=sys.stderr,
                )
                sys.exit(1)
    print(json.dumps({"compared": compared, "worst_px": worst, "flat": flat}))


if __name__ == "__main__":
    main()
