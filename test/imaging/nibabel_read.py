#!/usr/bin/python3
"""Reads NIfTI files with nibabel (the independent reader of imaging-anatomy.md §7.1) and prints
one JSON object per file, one per line: nibabel's best affine (RAS, voxel centres), both form codes, the NIfTI version,
the shape, the on-disk dtype, and whether every voxel (i, j, k) holds i + nx·j + nx·ny·k (the
known oblique volume's pattern)."""
import json
import sys

import nibabel as nib
import numpy as np


def describe(path):
    img = nib.load(path)
    hdr = img.header
    data = np.asanyarray(img.dataobj)
    i, j, k = np.indices(data.shape[:3])
    nx, ny = data.shape[0], data.shape[1]
    return {
        "affine": img.affine.tolist(),
        "sform_code": int(hdr["sform_code"]),
        "qform_code": int(hdr["qform_code"]),
        "version": 2 if isinstance(hdr, nib.Nifti2Header) else 1,
        "shape": list(data.shape),
        "dtype": str(hdr.get_data_dtype()),
        "values_ok": bool(np.array_equal(data.reshape(data.shape[:3]), i + nx * j + nx * ny * k)),
    }


for name in sys.argv[1:]:
    print(json.dumps(describe(name)))
