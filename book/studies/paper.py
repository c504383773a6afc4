"""The paper's configurations, printed numbers and grids, and one generator per reproduced result.

The printed numbers below are the paper's (they are what the book compares
with); everything the book shows beside them is computed by the functions here.
Each generator returns data; plotting lives in :mod:`tetherlib.plotting`.
"""

import math
from dataclasses import dataclass, field

import numpy as np

from tetherlib.maps import DEFAULT_ATOL, DEFAULT_RTOL, deployment_map
from tetherlib.parameters import to_nondimensional
from tetherlib.sweeps import log_values, sweep

SECTION_IV_ALTITUDE_M = 1200e3
"""Section IV mission: h = 1200 km."""
SECTION_IV_LENGTH_M = 2850.0
"""Section IV mission: L_f = 2.85 km."""


@dataclass(frozen=True)
class Configuration:
    """A dimensional configuration of the paper and what the paper prints for it."""

    label: str
    altitude_m: float
    length_m: float
    tension_N: float
    mass_kg: float
    speed_mps: float
    paper_ad: float | None = None
    paper_pfd: float | None = None
    paper_lp0: float | None = None
    paper_tension: float | None = None
    figure: str = ""

    @property
    def nondimensional(self):
        """(L̃′₀, T̃₀) from Eq. (7) with the library's constants."""
        return to_nondimensional(self.altitude_m, self.length_m, self.tension_N, self.mass_kg, self.speed_mps)


def _section_iv(tension_mN, mass_kg, speed_mps, ad, pfd, figure):
    return Configuration(f"T₀ = {tension_mN:g} mN, m̄ = {mass_kg:g} kg, L̇₀ = {speed_mps:g} m/s",
                         SECTION_IV_ALTITUDE_M, SECTION_IV_LENGTH_M, tension_mN * 1e-3, mass_kg, speed_mps,
                         paper_ad=ad, paper_pfd=pfd, figure=figure)


TABLE_1 = (
    # Figure numbers follow the running text (Fig. 7 = 50 mN, Fig. 8 = 75 mN; Section IV.C: Fig. 10
    # "identical to ... Fig. 7"); the captions, and the rows' order if it follows the figures, say the reverse.
    _section_iv(100, 10.0, 5.0, 43.32, 0.0, "Fig. 3"),
    _section_iv(100, 15.0, 5.0, 66.25, 0.51, "Fig. 4"),
    _section_iv(100, 17.5, 5.0, 76.98, 16.58, "Fig. 5"),
    _section_iv(100, 17.5, 4.0, 49.03, 0.0, "Fig. 6"),
    _section_iv(75, 17.5, 4.0, 68.65, 18.41, "Fig. 8"),
    _section_iv(50, 17.5, 4.0, 88.43, 48.14, "Fig. 7"),
    _section_iv(50, 17.5, 3.0, 64.07, 27.98, "Fig. 9"),
    _section_iv(50, 17.5, 4.0, 88.43, 48.14, "Fig. 10"),
    _section_iv(50, 17.5, 5.0, 100.0, 100.0, "Fig. 11"),
)
"""Table 1 (h = 1200 km, L_f = 2.85 km), in the paper's order (one configuration appears twice)."""

GRID_LP0 = np.array([0.2, 0.5, 0.8, 1.1, 1.4, 1.7, 2.0, 2.3, 2.6, 3.0, 3.5, 4.0, 4.5, 5.0, 6.0, 7.0,
                     8.0, 9.0, 10.0, 11.0, 12.0, 13.0, 14.0, 15.0, 16.0, 17.0, 18.0, 19.0, 20.0, 22.0])
"""30 values of L̃′₀ for Figs. 12–13 (the paper does not list its own; these span [0.2, 22] and contain
L̃′₀ = 2, which the paper quotes)."""

GRID_TENSION = np.array([0.1, 0.2, 0.5, 0.8, 1.1, 1.4, 1.7, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 10.0,
                         12.0, 15.0, 20.0, 25.0, 30.0, 40.0, 50.0, 60.0, 80.0, 100.0, 125.0, 150.0,
                         185.0, 220.0])
"""30 values of T̃₀ for Figs. 12–13, spanning [0.1, 220] and containing T̃₀ = 1.1 and 1.4 (quoted)."""

LOG_LP0_RANGE = (0.2, 22.0)
LOG_TENSION_RANGE = (0.1, 220.0)


def log_axes(points=101):
    """The log-spaced axes of Figs. 14–15: (L̃′₀ values, T̃₀ values)."""
    return log_values(*LOG_LP0_RANGE, points), log_values(*LOG_TENSION_RANGE, points)


@dataclass(frozen=True)
class CaseStep:
    """One step of a case study: a configuration, the paper's pair and what the paper concludes."""

    description: str
    configuration: Configuration
    paper_claim: str = ""


CASE_A = (
    CaseStep("initial design", Configuration("A0", 1000e3, 2400.0, 0.185, 10.0, 3.0,
                                             paper_lp0=1.01, paper_tension=5.02, figure="Figs. 16-17"),
             "AD below 25 %, PFD 0 %"),
    CaseStep("stiffer spring: 6 m/s", Configuration("A1", 1000e3, 2400.0, 0.185, 10.0, 6.0,
                                                    paper_lp0=2.02, paper_tension=5.02)),
    CaseStep("equal end bodies: m = 17.5 kg", Configuration("A2", 1000e3, 2400.0, 0.185, 17.5, 6.0,
                                                            paper_lp0=2.02, paper_tension=2.87,
                                                            paper_ad=71.28, paper_pfd=2.995,
                                                            figure="Figs. 18-20"),
             "AD in [50, 75) %, PFD in (0, 25) %"),
    CaseStep("less friction: 90 mN", Configuration("A3", 1000e3, 2400.0, 0.090, 17.5, 6.0,
                                                   paper_lp0=2.02, paper_tension=1.40,
                                                   paper_ad=100.0, paper_pfd=100.0, figure="Fig. 21"),
             "AD = PFD = 100 %"),
)
"""Section VI.A, mission adjustment (h = 1000 km, L_f = 2.4 km)."""

CASE_B_ALTITUDE_M = 1200e3
CASE_B_LENGTH_M = 3000.0
CASE_B_PAPER = dict(lf_omega2=0.0027482, omega_lf=2.8714, tension_range=(1.039, 7.27),
                    lp0_range=(1.048, 2.0896), full_points=((2.0, 1.1), (2.0, 1.4)),
                    chosen=(2.0, 1.4), speed_mps=5.75, tension_per_mass=0.0038, tension_mN=67.3)
"""Section VI.B, parameter selection (h = 1200 km, L_f = 3 km): the numbers the paper prints.
(The paper prints T₀/m̄ in "mN/kg"; the values are N/kg.)"""


@dataclass
class TableRow:
    configuration: Configuration
    lp0: float
    tension: float
    result: object = field(repr=False)

    @property
    def ad(self):
        return self.result.average_deployment

    @property
    def pfd(self):
        return self.result.full_deployment


def table_1(step_deg=5.0, rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL):
    """Table 1 and Figs. 3–11 recomputed: one :class:`TableRow` (with its map) per configuration."""
    rows = []
    for configuration in TABLE_1:
        lp0, tension = configuration.nondimensional
        rows.append(TableRow(configuration, lp0, tension, deployment_map(lp0, tension, step_deg, rtol, atol)))
    return rows


def nondimensional_grid(lp0=GRID_LP0, tension=GRID_TENSION, step_deg=5.0, rtol=DEFAULT_RTOL,
                        atol=DEFAULT_ATOL, progress=True):
    """Figs. 12–13: AD and PFD over the 30 × 30 grid (cached)."""
    return sweep(lp0, tension, step_deg, rtol, atol, progress=progress)


def log_maps(points=101, step_deg=5.0, rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL, progress=True):
    """Figs. 14–15: AD and PFD over the 101 × 101 log-spaced grid (cached)."""
    lp0, tension = log_axes(points)
    return sweep(lp0, tension, step_deg, rtol, atol, progress=progress)


@dataclass(frozen=True)
class IndexEntry:
    """One paper figure (or Table 1) and where the book reproduces it, with the paper's printed AD/PFD
    (or its verbal reading) beside the book's at the same (L̃′₀, T̃₀)."""

    figure: str
    shows: str
    chapter: str
    anchor: str         # the name of the book's figure or table that reproduces it (fig-NN-slug, tab-NN-slug)
    pair: tuple | None
    paper: str
    book_ad: float
    book_pfd: float


def _printed(ad, pfd):
    return f"AD {ad:g} %, PFD {pfd:g} %"


def figure_index(step_deg=5.0, rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL):
    """Figs. 3–22 and Table 1 of the paper: where the book reproduces each, and the deployment the
    paper prints (or reads off its charts) beside the book's, computed here at the paper's pairs.

    Each AD/PFD is one deployment map (a few milliseconds); ``step_deg=5`` is the paper's IP grid.

    Returns
    -------
    list of IndexEntry
    """

    def computed(pair):
        result = deployment_map(*pair, step_deg, rtol, atol)
        return result.average_deployment, result.full_deployment

    entries = []
    readings = {"Fig. 7": "Fig. 7 in the text (Fig. 8 by the captions)",
                "Fig. 8": "Fig. 8 in the text (Fig. 7 by the captions)"}
    for c in sorted(TABLE_1, key=lambda c: int(c.figure.split()[-1])):
        pair = c.nondimensional
        shows = f"deployment over the IPs at {c.label}"
        if c.figure in readings:
            shows = f"{readings[c.figure]}: {shows}"
        entries.append(IndexEntry(c.figure, shows, "02_dimensional", "fig-02-surface" if c.figure == "Fig. 8" else "fig-02-maps", pair,
                                  _printed(c.paper_ad, c.paper_pfd), *computed(pair)))
    entries.append(IndexEntry("Table 1", "AD and PFD of the nine configurations of Figs. 3–11",
                              "02_dimensional", "tab-02-table-1", None,
                              "the nine rows above", math.nan, math.nan))
    quoted = CASE_B_PAPER["full_points"]
    for figure, shows, anchor in (("Fig. 12", "AD over the 30 × 30 grid of (L̃′₀, T̃₀)", "fig-03-grid-ad"),
                                  ("Fig. 13", "PFD over the 30 × 30 grid", "fig-03-grid-pfd")):
        for pair in quoted:
            entries.append(IndexEntry(figure, shows, "03_nondimensional", anchor,
                                      tuple(pair), "AD 100 %, PFD 100 % (Section VI.B)", *computed(pair)))
    edge = (LOG_LP0_RANGE[1], LOG_TENSION_RANGE[1])
    for figure, shows, anchor in (("Fig. 14", "AD over 101 × 101 log-spaced (L̃′₀, T̃₀)", "fig-03-log-ad"),
                                  ("Fig. 15", "PFD over the same log-spaced pairs", "fig-03-log-pfd")):
        entries.append(IndexEntry(figure, shows, "03_nondimensional", anchor, edge,
                                  "AD = PFD = 100 % for L̃′₀ ≥ 22, any T̃₀ (hardest: T̃₀ = 220)", *computed(edge)))
    a0, a1, a2, a3 = (step.configuration for step in CASE_A)
    for figure, shows, step, section in (
            ("Fig. 16", "AD on the subgrid around the initial design", a0, "fig-04-case-a-grid"),
            ("Fig. 17", "PFD on the same subgrid", a0, "fig-04-case-a-grid"),
            ("Fig. 18", "AD log map with the design after two changes", a2, "fig-04-case-a-path"),
            ("Fig. 19", "PFD log map, the same point", a2, "fig-04-case-a-path")):
        pair = (step.paper_lp0, step.paper_tension)
        reading = CASE_A[[s.configuration for s in CASE_A].index(step)].paper_claim
        entries.append(IndexEntry(figure, shows, "04_applications", section, pair, f"read off: {reading}",
                                  *computed(pair)))
    for figure, shows, step, anchor in (("Fig. 20", "deployment over the IPs after two changes", a2, "fig-04-fig-20"),
                                        ("Fig. 21", "deployment over the IPs, final design (90 mN)", a3, "fig-04-fig-21")):
        pair = (step.paper_lp0, step.paper_tension)
        entries.append(IndexEntry(figure, shows, "04_applications", anchor, pair,
                                  _printed(step.paper_ad, step.paper_pfd), *computed(pair)))
    for pair in quoted:
        entries.append(IndexEntry("Fig. 22", "AD subgrid inside case B's reachable box", "04_applications",
                                  "fig-04-fig-22", tuple(pair),
                                  "AD 100 %, PFD 100 % (the box's two full points)", *computed(pair)))
    return entries
