"""The paper's published numbers: the comparison column of the study reports, and nothing else.

Source: the reproduced paper (described in the README), Table 4 ("Percentage RMSE of
identified dynamic axle forces", SNR 20, one profile per cell) and Table 5 ("IRI of true and
identified road profile heights under wheel 2 on 100m profile"), §3.1. These values are only
*shown beside* ours; no part of vbi is fitted or tuned to them.
"""

from __future__ import annotations

from types import MappingProxyType

__all__ = ["PAPER_TABLE4", "PAPER_TABLE4_SUMMARY", "PAPER_TABLE5", "PAPER_SOURCE"]

PAPER_SOURCE = "the paper's Tables 4 and 5, §3.1 (the paper is named in the README)"

#: Table 4: (road class, span [m]) -> (RMSE axle 1, RMSE axle 2) [%].
PAPER_TABLE4 = MappingProxyType(
    {
        ("A", 15): (8.15, 5.65), ("A", 25): (6.18, 8.32), ("A", 35): (9.62, 7.31),
        ("B", 15): (8.11, 8.38), ("B", 25): (9.86, 8.70), ("B", 35): (6.36, 7.34),
        ("C", 15): (11.46, 6.38), ("C", 25): (8.51, 5.99), ("C", 35): (6.03, 5.20),
        ("D", 15): (7.74, 6.23), ("D", 25): (8.63, 7.21), ("D", 35): (7.51, 7.98),
        ("E", 15): (9.51, 5.99), ("E", 25): (10.12, 8.22), ("E", 35): (7.51, 8.97),
    }
)

#: Table 4 text (§3.1.1): mean and standard deviation of all 30 values [%].
PAPER_TABLE4_SUMMARY = MappingProxyType({"mean": 7.77, "std": 1.49})

#: Table 5: road class -> (true IRI [m/km], identified IRI [m/km], error [%]).
PAPER_TABLE5 = MappingProxyType(
    {
        "A": (1.99, 1.83, 8.0),
        "B": (4.01, 3.83, 4.5),
        "C": (9.47, 8.82, 6.9),
        "D": (10.66, 10.01, 6.1),
        "E": (28.16, 26.2, 7.0),
    }
)
