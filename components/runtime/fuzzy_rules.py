"""The paper's knowledge bases as data: the 3x3 PI rule base, Table II and Fig. 5.

The PI rule base (DESIGN section 6): three triangular terms N, Z, P per
input on [-1, 1], rows E = N, Z, P, columns DE = N, Z, P; the output terms
of each ``output_span`` (1: cut to [-1, 1], 2: full triangles on [-2, 2])
and the four PI systems (span x inference) built from them. Table II and the
Fig. 5 terms are kept on a normalised universe [0, 1] (the paper prints no
numbers). Standard library only.
"""

from __future__ import annotations

from .fuzzy_engine import INFERENCES, MamdaniSystem, Triangle

__all__ = ["PI_TERMS", "PI_TABLE", "PI_RULES", "PI_OUTPUT_TERMS", "PI_UNIVERSES", "PI_SYSTEM",
           "PI_SYSTEMS", "pi_system", "mode_name", "FIG5_TERMS", "TABLE_II", "table_ii_system"]


# -- the paper's 3x3 PI rule base (DESIGN section 6) ---------------------------
PI_TERMS = {"N": Triangle(-1.0, -1.0, 0.0), "Z": Triangle(-1.0, 0.0, 1.0),
            "P": Triangle(0.0, 1.0, 1.0)}

#: rows E = N, Z, P; columns DE = N, Z, P; entries dU
PI_TABLE = (("N", "N", "Z"),
            ("N", "Z", "P"),
            ("Z", "P", "P"))

PI_RULES = {(e, de): PI_TABLE[i][j]
            for i, e in enumerate("NZP") for j, de in enumerate("NZP")}

#: output terms per ``output_span``: 1 = cut to [-1, 1] (N = max(0, -y), Z, P = max(0, y):
#: the paper's reading, zero gain at the origin), 2 = the full triangles on [-2, 2]
PI_OUTPUT_TERMS = {
    1: PI_TERMS,
    2: {"N": Triangle(-2.0, -1.0, 0.0), "Z": Triangle(-1.0, 0.0, 1.0),
        "P": Triangle(0.0, 1.0, 2.0)},
}
#: output universe per ``output_span``
PI_UNIVERSES = {1: (-1.0, 1.0), 2: (-2.0, 2.0)}

#: the PI system of every (output_span, inference), inference indexing INFERENCES
PI_SYSTEMS = {(span, inference): MamdaniSystem([PI_TERMS, PI_TERMS], PI_OUTPUT_TERMS[span],
                                               PI_RULES, PI_UNIVERSES[span], method)
              for span in PI_OUTPUT_TERMS for inference, method in enumerate(INFERENCES)}

#: the paper's: output span 1, min-max inference
PI_SYSTEM = PI_SYSTEMS[(1, 0)]


def pi_system(output_span: int = 1, inference: int = 0) -> MamdaniSystem:
    """The PI system of the FuzzyPrefilter parameters ``output_span`` and ``inference``.

    Raises
    ------
    ValueError
        Naming the parameter, if either is not one of the table's values.
    """
    if output_span not in PI_OUTPUT_TERMS:
        raise ValueError(f"output_span must be one of {sorted(PI_OUTPUT_TERMS)}, "
                         f"got {output_span!r}")
    if inference not in range(len(INFERENCES)):
        raise ValueError(f"inference must be one of {list(range(len(INFERENCES)))} "
                         f"({', '.join(INFERENCES)}), got {inference!r}")
    return PI_SYSTEMS[(int(output_span), int(inference))]


def mode_name(output_span: int = 1, inference: int = 0) -> str:
    """A short name of a mode, e.g. ``"span2_product-sum"``."""
    pi_system(output_span, inference)
    return f"span{int(output_span)}_{INFERENCES[int(inference)]}"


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
