"""Unit conversions at the edges (SI inside, mm in files and tables): one meaning per name."""

MM = 1e-3  # metres per millimetre: a length in mm × MM is in metres
MM_PER_M = 1e3  # millimetres per metre: a length in metres × MM_PER_M is in mm (exact inverse of MM's scaling)
