#!/usr/bin/python3
"""Writes the known oblique volume of imaging-anatomy.md §2 with nibabel, its geometry computed
here from the angles (not from pcnl): 37 × 41 × 29 voxels, spacing (0.7, 0.9, 1.6) mm, direction
R_z(20°)·R_x(−35°), origin (−120.25, 33.5, 17.75) LPS, value i + 37 j + 37·41 k, uint16.
NIfTI stores RAS, so the affine is F·[A o] with F = diag(−1, −1, 1).

usage: nibabel_write.py MODE PATH [MODE PATH …], MODE one of
  sform   NIfTI-1, sform code 1; qform code 0 (its fields hold a shifted affine: must be ignored)
  qform   NIfTI-1, qform code 1; sform code 0 (its rows hold a shifted affine: must be ignored)
  big     NIfTI-1, big-endian >u2, both forms, codes 1
  nifti2  NIfTI-2, both forms, codes 1"""
import sys

import nibabel as nib
import numpy as np

z, x = np.radians(20.0), np.radians(-35.0)
rz = np.array([[np.cos(z), -np.sin(z), 0], [np.sin(z), np.cos(z), 0], [0, 0, 1]])
rx = np.array([[1, 0, 0], [0, np.cos(x), -np.sin(x)], [0, np.sin(x), np.cos(x)]])
a_lps = rz @ rx @ np.diag([0.7, 0.9, 1.6])
o_lps = np.array([-120.25, 33.5, 17.75])
flip = np.diag([-1.0, -1.0, 1.0])
affine = np.eye(4)
affine[:3, :3] = flip @ a_lps
affine[:3, 3] = flip @ o_lps
shifted = affine.copy()
shifted[:3, 3] += [5.0, -7.0, 3.0]

i, j, k = np.indices((37, 41, 29))
data = (i + 37 * j + 37 * 41 * k).astype(np.uint16)


def write(mode, path):
    # The header is built first and the image made with affine None, so nibabel keeps these forms
    # (an image affine would make it rewrite them on save).
    hdr = nib.Nifti2Header() if mode == "nifti2" else nib.Nifti1Header(endianness=">" if mode == "big" else "<")
    hdr.set_data_dtype(">u2" if mode == "big" else np.uint16)
    hdr.set_xyzt_units("mm")
    if mode == "sform":
        hdr.set_sform(affine, code=1)
        hdr.set_qform(shifted, code=0)
    elif mode == "qform":
        hdr.set_qform(affine, code=1)
        hdr.set_sform(shifted, code=0)
    else:
        hdr.set_sform(affine, code=1)
        hdr.set_qform(affine, code=1)
    img = (nib.Nifti2Image if mode == "nifti2" else nib.Nifti1Image)(data, None, header=hdr)
    nib.save(img, path)


for m, p in zip(sys.argv[1::2], sys.argv[2::2]):
    write(m, p)
