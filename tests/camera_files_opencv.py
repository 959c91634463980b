"""Calibration files as OpenCV and ROS write them, for tests/camera_files.rs.

    camera_files_opencv.py CASES.json

CASES.json is {"dir": ..., "size": [w, h], "K0": 3 x 3, "D0": [5], "K1": 3 x 3, "D1": [5],
"R": 3 x 3, "T": [3]} as the test writes it. Into "dir" this writes, with OpenCV's own
cv2.FileStorage (so the files are what calibrateCamera / stereoCalibrate users have):

    left.yaml    image_width, image_height, camera_matrix = K0, distortion_coefficients = D0
    left.json    the same, as FileStorage JSON
    stereo.yml   M1, D1 = K0, D0; M2, D2 = K1, D1; R, T (c1P = R c0P + T)
    stereo_m.yml the same without the image size, T in metres

and with PyYAML a ROS camera_info of camera 1 as camera_calibration writes it:

    right.yaml   image_width, image_height, camera_name, camera_matrix, distortion_model
                 (plumb_bob), distortion_coefficients, rectification_matrix,
                 projection_matrix

Prints the OpenCV version and the files written.
"""

import json
import os
import sys

import cv2
import numpy as np
import yaml


def storage(path, entries):
    fs = cv2.FileStorage(path, cv2.FILE_STORAGE_WRITE)
    for key, value in entries:
        fs.write(key, value)
    fs.release()


def main():
    with open(sys.argv[1]) as f:
        case = json.load(f)
    out = case["dir"]
    w, h = case["size"]
    k0, d0 = np.array(case["K0"], float), np.array([case["D0"]], float)
    k1, d1 = np.array(case["K1"], float), np.array([case["D1"]], float)
    r, t = np.array(case["R"], float), np.array(case["T"], float).reshape(3, 1)
    single = [("image_width", w), ("image_height", h), ("camera_matrix", k0),
              ("distortion_coefficients", d0)]
    storage(os.path.join(out, "left.yaml"), single)
    storage(os.path.join(out, "left.json"), single)
    storage(os.path.join(out, "stereo.yml"),
            [("image_width", w), ("image_height", h), ("M1", k0), ("D1", d0),
             ("M2", k1), ("D2", d1), ("R", r), ("T", t)])
    storage(os.path.join(out, "stereo_m.yml"),
            [("M1", k0), ("D1", d0), ("M2", k1), ("D2", d1), ("R", r), ("T", t / 1000.0)])
    p1 = np.hstack([k1, np.zeros((3, 1))])
    info = {
        "image_width": w,
        "image_height": h,
        "camera_name": "right",
        "camera_matrix": {"rows": 3, "cols": 3, "data": k1.flatten().tolist()},
        "distortion_model": "plumb_bob",
        "distortion_coefficients": {"rows": 1, "cols": 5, "data": d1.flatten().tolist()},
        "rectification_matrix": {"rows": 3, "cols": 3, "data": np.eye(3).flatten().tolist()},
        "projection_matrix": {"rows": 3, "cols": 4, "data": p1.flatten().tolist()},
    }
    with open(os.path.join(out, "right.yaml"), "w") as f:
        yaml.safe_dump(info, f)
    print(json.dumps({"opencv": cv2.__version__,
                      "files": sorted(os.listdir(out))}))


if __name__ == "__main__":
    main()
