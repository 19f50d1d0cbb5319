"""The paper's knowledge bases as data: the 3x3 PI rule base, Table II and Fig. 5.

The PI rule base (DESIGN section 6): three triangular terms N, Z, P per
input on [-1, 1], rows E = N, Z, P, columns DE = N, Z, P. Table II and the
Fig. 5 terms are kept on a normalised universe [0, 1] (the paper prints no
numbers). Standard library only.
"""

from __future__ import annotations

from .fuzzy_engine import MamdaniSystem, Triangle

__all__ = ["PI_TERMS", "PI_TABLE", "PI_RULES", "PI_SYSTEM", "FIG5_TERMS", "TABLE_II",
           "table_ii_system"]


# -- the paper's 3x3 PI rule base (DESIGN section 6) ---------------------------
PI_TERMS = {"N": Triangle(-1.0, -1.0, 0.0), "Z": Triangle(-1.0, 0.0, 1.0),
            "P": Triangle(0.0, 1.0, 1.0)}

#: rows E = N, Z, P; columns DE = N, Z, P; entries dU
PI_TABLE = (("N", "N", "Z"),
            ("N", "Z", "P"),
            ("Z", "P", "P"))

PI_RULES = {(e, de): PI_TABLE[i][j]
            for i, e in enumerate("NZP") for j, de in enumerate("NZP")}

PI_SYSTEM = MamdaniSystem([PI_TERMS, PI_TERMS], PI_TERMS, PI_RULES, (-1.0, 1.0))


# -- the paper's Table II knowledge base and Fig. 5 terms, as data -------------
#: Fig. 5 terms on a normalised universe [0, 1] (the paper prints no numbers).
FIG5_TERMS = {
    "ore_size": {"SMALL": Triangle(0.0, 0.0, 0.5), "MEDIUM": Triangle(0.0, 0.5, 1.0),
                 "HIGH": Triangle(0.5, 1.0, 1.0)},
    "feed_water": {"SMALL": Triangle(0.0, 0.0, 0.5), "MEDIUM": Triangle(0.0, 0.5, 1.0),
                   "LARGE": Triangle(0.5, 1.0, 1.0)},
    "product_size": {"SMALL": Triangle(0.0, 0.0, 0.5), "MEDIUM": Triangle(0.0, 0.5, 1.0),
                     "LARGE": Triangle(0.5, 1.0, 1.0)},
}

#: Table II: rule set -> feed water row -> consequents for ore size SMALL, MEDIUM, HIGH.
TABLE_II = {
    "EXACT SIZE": {"SMALL": ("SMALL", "SMALL", "MEDIUM"),
                   "MEDIUM": ("SMALL", "MEDIUM", "LARGE"),
                   "LARGE": ("SMALL", "MEDIUM", "LARGE")},
    "OTHER SIZES": {"SMALL": ("SMALL", "MEDIUM", "LARGE"),
                    "MEDIUM": ("SMALL", "MEDIUM", "LARGE"),
                    "LARGE": ("MEDIUM", "LARGE", "LARGE")},
}


def table_ii_system(rule_set: str) -> MamdaniSystem:
    """Mamdani system (inputs ore size, feed water) of one Table II rule set."""
    try:
        table = TABLE_II[rule_set]
    except KeyError:
        raise ValueError(f"Table II has rule sets {sorted(TABLE_II)}, "
                         f"not {rule_set!r}") from None
    ore_terms = list(FIG5_TERMS["ore_size"])
    rules = {(ore, water): row[k]
             for water, row in table.items() for k, ore in enumerate(ore_terms)}
    return MamdaniSystem([FIG5_TERMS["ore_size"], FIG5_TERMS["feed_water"]],
                         FIG5_TERMS["product_size"], rules, (0.0, 1.0))
