"""The paper rig's nominal closed loop, in numpy, independently of laservs.

    laws_numpy.py

Implements docs/model.md's rig (plane, camera 0 by look-at, projection), the discretisation
(the spot, its image, the law, saturation |w| <= w_max, z_{k+1} = Rot(2 w dt) z_k by
Rodrigues, renormalised) and three interaction-matrix laws:

    standard          z' = L(x, z)^+ pd                     (law 1)
    standard-desired  z' = L(x*, z*)^+ pd                   L at the target
    standard-mean     z' = ((L(x, z) + L(x*, z*)) / 2)^+ pd

with w = 1/2 z x z', pd = -lambda e, L = (d/Z) K [[1,0,-x],[0,1,-y],[0,0,0]] R^T (I - z n^T/(n.z)),
x* = K^-1 p*, z* the beam that reaches the plane at the back-projection of p*, and the
pseudo-inverse of the rank-2 matrix taken as numpy.linalg.pinv does. Prints, per law, JSON
{"law", "e0", "e_0.1", "e_1", "straightness", "t90"} (docs/model.md, "Reference numbers").
The standard law's row reproduces the reference table, which checks this implementation.
"""

import json

import numpy as np

DT, STEPS, GAIN, MAX_RATE = 1e-3, 1000, 10.0, 50.0
N = np.array([-np.sin(0.3), 0.0, np.cos(0.3)])
DELTA = 30.0 * np.cos(0.3)
K = np.array([[800.0, 0.0, 320.0], [0.0, 800.0, 240.0], [0.0, 0.0, 1.0]])
C = np.array([8.0, -5.0, 0.0])


def unit(v):
    return v / np.linalg.norm(v)


def look_at(c, at, down=np.array([0.0, 1.0, 0.0])):
    z = unit(at - c)
    x = unit(np.cross(down, z))
    return np.column_stack([x, np.cross(z, x), z])


R = look_at(C, np.array([0.0, 0.0, 30.0]))


def spot(z):
    return DELTA / N.dot(z) * z


def project(p):
    q = K @ (R.T @ (p - C))
    return q / q[2]


def interaction(x, z):
    d = DELTA / N.dot(z)
    depth = (R.T @ (d * z - C))[2]
    image = np.array([[1.0, 0.0, -x[0]], [0.0, 1.0, -x[1]], [0.0, 0.0, 0.0]])
    projector = np.eye(3) - np.outer(z, N) / N.dot(z)
    return (d / depth) * K @ image @ R.T @ projector


def rotate(z, w):
    angle = 2.0 * np.linalg.norm(w) * DT
    if angle == 0.0:
        return z
    a = w / np.linalg.norm(w)
    z = z * np.cos(angle) + np.cross(a, z) * np.sin(angle) + a * a.dot(z) * (1 - np.cos(angle))
    return unit(z)


def run(law):
    z = unit(np.array([-0.12, 0.10, 1.0]))
    target = project(spot(unit(np.array([0.10, -0.08, 1.0]))))
    # The desired beam: the back-projection of p* meets the plane.
    ray = R @ np.linalg.solve(K, target)
    z_star = unit(C + (DELTA - N.dot(C)) / N.dot(ray) * ray)
    l_star = interaction(np.linalg.solve(K, target), z_star)
    pixels = []
    for k in range(STEPS + 1):
        p = project(spot(z))
        pixels.append(p[:2])
        if k == STEPS:
            break
        pd = -GAIN * (p - target)
        pd[2] = 0.0
        l_cur = interaction(np.linalg.solve(K, p), z)
        l = {"standard": l_cur, "standard-desired": l_star,
             "standard-mean": 0.5 * (l_cur + l_star)}[law]
        zdot = np.linalg.pinv(l) @ pd
        w = 0.5 * np.cross(z, zdot)
        if np.linalg.norm(w) > MAX_RATE:
            w *= MAX_RATE / np.linalg.norm(w)
        z = rotate(z, w)
    pixels = np.array(pixels)
    e = np.linalg.norm(pixels - target[:2], axis=1)
    seg = target[:2] - pixels[0]
    t = np.clip((pixels - pixels[0]) @ seg / seg.dot(seg), 0.0, 1.0)
    straight = np.linalg.norm(pixels - (pixels[0] + np.outer(t, seg)), axis=1).max()
    t90 = DT * int(np.argmax(e <= 0.1 * e[0]))
    return {"law": law, "e0": e[0], "e_0.1": e[100], "e_1": e[STEPS],
            "straightness": straight, "t90": t90}


if __name__ == "__main__":
    print(json.dumps([run(law) for law in ["standard", "standard-desired", "standard-mean"]]))
