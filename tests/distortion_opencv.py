"""laservs's plumb_bob lens distortion against OpenCV.

    distortion_opencv.py CASES.json

CASES.json is a list of cases, each {"K": 3 x 3, "D": [k1, k2, p1, p2, k3], "raw": [[u, v], ...],
"ideal": [[u, v], ...], "projected": [[u, v], ...]} as tests/distortion.rs writes it: `raw` are
raw pixels spread over the whole image, `ideal` laservs's undistortion of each (the ideal pixel
K x of the normalised point x whose distortion is K^-1 raw), `projected` laservs's projection
K distort(x) of each x. OpenCV recomputes both:

    cv2.undistortPoints(raw, K, D, P=K, criteria=(COUNT | EPS, 200, 1e-14))
    cv2.projectPoints((x, y, 1), rvec = 0, tvec = 0, K, D)

and every pixel must agree to 1e-9 px (OpenCV's default of 5 iterations would be 0.2 px off at
k1 = -0.5: the criteria are given).

Prints {"compared": N, "worst_undistorted_px": ..., "worst_projected_px": ...} and exits 1
naming the first disagreement.
"""

import json
import sys

import cv2
import numpy as np

PX_TOL = 1e-9
CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 200, 1e-14)


def undistorted(k, d, raw):
    pts = np.asarray(raw, dtype=np.float64).reshape(1, -1, 2)
    if hasattr(cv2, "undistortPointsIter"):  # OpenCV 4
        out = cv2.undistortPointsIter(pts, k, d, None, k, CRITERIA)
    else:  # OpenCV 5 takes the criteria in undistortPoints
        out = cv2.undistortPoints(pts, k, d, None, k, criteria=CRITERIA)
    return out.reshape(-1, 2)


def projected(k, d, ideal):
    kinv = np.linalg.inv(k)
    pts = np.asarray(ideal, dtype=np.float64)
    x = (kinv @ np.column_stack([pts, np.ones(len(pts))]).T).T
    x = x / x[:, 2:3]
    zero = np.zeros(3)
    out, _ = cv2.projectPoints(x.reshape(-1, 1, 3), zero, zero, k, d)
    return out.reshape(-1, 2)


def main():
    cases = json.load(open(sys.argv[1]))
    compared = 0
    worst = [0.0, 0.0]
    for c, case in enumerate(cases):
        k = np.array(case["K"], dtype=np.float64)
        d = np.array(case["D"], dtype=np.float64)
        theirs = [undistorted(k, d, case["raw"]), None]
        theirs[1] = projected(k, d, theirs[0])
        ours = [np.asarray(case["ideal"]), np.asarray(case["projected"])]
        for which, name in enumerate(["undistorted", "projected"]):
            err = np.linalg.norm(theirs[which] - ours[which], axis=1)
            worst[which] = max(worst[which], float(err.max()))
            bad = np.flatnonzero(err > PX_TOL)
            if len(bad):
                i = int(bad[0])
                print(
                    f"case {c} (D = {case['D']}), point {i} (raw {case['raw'][i]}): {name} "
                    f"{ours[which][i].tolist()} vs OpenCV's {theirs[which][i].tolist()}, "
                    f"{err[i]:.3g} px apart",
                    file=sys.stderr,
                )
                sys.exit(1)
        compared += len(case["raw"])
    print(json.dumps({"compared": compared, "worst_undistorted_px": worst[0],
                      "worst_projected_px": worst[1]}))


if __name__ == "__main__":
    main()
