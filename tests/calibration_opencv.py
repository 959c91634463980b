"""laservs's calibration by procedure against OpenCV.

    calibration_opencv.py CASES.json

CASES.json is a list of replayed trials (`replay --json`'s document, as the Rust test writes
it). For each trial and each camera, the poses the calibration used (those every camera saw)
are handed to OpenCV's 8-point algorithm:

    cv2.findFundamentalMat(pixels, laser, cv2.FM_8POINT)

with `laser` = the encoder's readings as x = z / z_z, so that OpenCV's convention
(p2ᵀ F p1 = 0) is laservs's x̃ᵀ F̂ m̃ = 0. laservs's F̂ must equal OpenCV's up to scale and sign
to 1e-6 (both scaled to unit Frobenius norm). The diagnostics are recomputed here from their
definitions, with the true E_i = [C_i]x R_i built in numpy from the replay's true cameras (not by
laservs): f_error_deg (the angle between F̂_i K_i and E_i, in normalised image coordinates) to
1e-6 deg, residual_px to 1e-6 relative.

Prints {"compared": N, "worst": ...} and exits 1 naming the first disagreement.
"""

import json
import sys

import cv2
import numpy as np

F_TOL = 1e-6


def unit(m):
    m = np.asarray(m, dtype=np.float64)
    return m / np.linalg.norm(m)


def aligned_diff(a, b):
    a, b = unit(a), unit(b)
    if np.sum(a * b) < 0:
        b = -b
    return float(np.max(np.abs(a - b)))


def angle_deg(a, b):
    """The angle between two matrices as unit 9-vectors, sign aligned (2 atan2 keeps its
    digits near 0, where arccos loses half of them)."""
    a, b = unit(a), unit(b)
    if np.sum(a * b) < 0:
        b = -b
    return float(np.degrees(2 * np.arctan2(np.linalg.norm(a - b), np.linalg.norm(a + b))))


def cross(c):
    return np.array([[0, -c[2], c[1]], [c[2], 0, -c[0]], [-c[1], c[0], 0]], dtype=np.float64)


def main():
    cases = json.load(open(sys.argv[1]))
    compared, worst = 0, {"f": 0.0, "f_error_deg": 0.0, "residual": 0.0}
    for case in cases:
        name = case["name"]
        cal = case["replay"]["scenario"]["calibration"]
        truth = case["replay"]["scenario"]["cameras"]
        used = [p for p in cal["poses"] if p["used"]]
        z = np.array([p["z_measured"] for p in used], dtype=np.float64)
        laser = z[:, :2] / z[:, 2:3]
        for i, cam in enumerate(cal["cameras"]):
            if cam is None:
                continue
            pixels = np.array([p["pixels"][i] for p in used], dtype=np.float64)
            f_cv, _ = cv2.findFundamentalMat(pixels, laser, cv2.FM_8POINT)
            if f_cv is None or f_cv.shape != (3, 3):
                sys.exit(f"{name}: camera {i}: OpenCV found no F")
            d = aligned_diff(cam["F"], f_cv)
            worst["f"] = max(worst["f"], d)
            if d > F_TOL:
                sys.exit(f"{name}: camera {i}: F differs from OpenCV's by {d:.3e}")
            k = np.array(truth[i]["K"], dtype=np.float64)
            r = np.array(truth[i]["R"], dtype=np.float64)
            c = np.array(truth[i]["C"], dtype=np.float64)
            e_true = cross(c) @ r
            e = abs(angle_deg(np.array(cam["F"]) @ k, e_true) - cam["f_error_deg"])
            worst["f_error_deg"] = max(worst["f_error_deg"], e)
            if e > 1e-6:
                sys.exit(f"{name}: camera {i}: f_error_deg {cam['f_error_deg']} is {e:.3e} off")
            f = np.array(cam["F"], dtype=np.float64)
            xh = np.hstack([laser, np.ones((len(laser), 1))])
            mh = np.hstack([pixels, np.ones((len(pixels), 1))])
            lines = xh @ f  # row j: (Fᵀ x̃_j)ᵀ
            dist = np.abs(np.sum(lines * mh, axis=1)) / np.linalg.norm(lines[:, :2], axis=1)
            rms = float(np.sqrt(np.mean(dist**2)))
            rel = abs(rms - cam["residual_px"]) / max(rms, 1e-12)
            worst["residual"] = max(worst["residual"], rel)
            if rel > 1e-6:
                sys.exit(f"{name}: camera {i}: residual_px {cam['residual_px']} vs {rms}")
            compared += 1
    print(json.dumps({"compared": compared, "worst": worst}))


if __name__ == "__main__":
    main()
