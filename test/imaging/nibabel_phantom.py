#!/usr/bin/python3
"""nibabel (the independent NIfTI reader of imaging-anatomy.md §5) and a few lines of our own
NRRD parsing (header text, gzip) against pcnl-phantom's output folder DIR. Prints one JSON
object: for phantom.nii.gz and phantom-n2.nii nibabel's affine (RAS) mapped to LPS by
F = diag(-1, -1, 1), the largest difference from the NRRD header's LPS affine, the NIfTI version,
both form codes, the datatype, and whether nibabel's voxels equal the NRRD's; truth.json's
skin_calyx_mm (the file must parse as JSON)."""
import gzip
import json
import re
import sys

import nibabel as nib
import numpy as np


def nrrd(path):
    raw = open(path, "rb").read()
    end = raw.index(b"\n\n")
    header = raw[:end].decode("ascii")
    fields = dict(line.split(": ", 1) for line in header.splitlines()[1:] if ": " in line and not line.startswith("#"))
    assert fields["space"] == "left-posterior-superior", fields["space"]
    assert fields["encoding"] == "gzip", fields["encoding"]
    sizes = [int(s) for s in fields["sizes"].split()]
    dirs = [[float(x) for x in v.split(",")] for v in re.findall(r"\(([^)]*)\)", fields["space directions"])]
    origin = [float(x) for x in re.findall(r"\(([^)]*)\)", fields["space origin"])[0].split(",")]
    data = np.frombuffer(gzip.decompress(raw[end + 2:]), dtype=np.uint8)
    voxels = data.reshape(sizes[::-1]).transpose(2, 1, 0)  # x fastest in the file
    affine = np.eye(4)
    affine[:3, :3] = np.array(dirs).T
    affine[:3, 3] = origin
    return affine, voxels


def main(folder):
    lps_affine, voxels = nrrd(folder + "/phantom.nrrd")
    flip = np.diag([-1.0, -1.0, 1.0, 1.0])
    out = {"nrrd_affine": lps_affine.tolist(), "nrrd_shape": list(voxels.shape)}
    for key, name in (("nifti1", "phantom.nii.gz"), ("nifti2", "phantom-n2.nii")):
        img = nib.load(folder + "/" + name)
        hdr = img.header
        data = np.asanyarray(img.dataobj)
        lps = flip @ img.affine
        out[key] = {
            "affine_lps": lps.tolist(),
            "max_affine_diff_mm": float(np.max(np.abs(lps - lps_affine))),
            "version": 2 if isinstance(hdr, nib.Nifti2Header) else 1,
            "sform_code": int(hdr["sform_code"]),
            "qform_code": int(hdr["qform_code"]),
            "dtype": str(hdr.get_data_dtype()),
            "voxels_equal_nrrd": bool(data.shape == voxels.shape and np.array_equal(data, voxels)),
        }
    out["truth_skin_calyx_mm"] = json.load(open(folder + "/truth.json"))["skin_calyx_mm"]
    print(json.dumps(out))


main(sys.argv[1])
