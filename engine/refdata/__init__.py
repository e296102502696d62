"""Measured reference data shipped with the engine (each folder's README gives its source).

:func:`references` lists the datasets as named time series for the service's ``/compare`` and
``/references``. A dataset published in dimensionless form carries its own scales
(:class:`Scaling`): a probe series in SI units is divided by them before it is compared.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from importlib import resources

import numpy as np

_ROOT = resources.files(__name__)


def _read_csv(folder: str, name: str) -> tuple[list[str], np.ndarray]:
    with _ROOT.joinpath(folder, name).open() as f:
        rows = list(csv.reader(f))
    return rows[0], np.array(rows[1:], dtype=float)


def martin_moyce_front() -> np.ndarray:
    """Columns T = t sqrt(2g/a) and Z/a of the surge front (Martin & Moyce 1952, a = 2.25 in)."""
    return _read_csv("martin_moyce_1952", "front_a2.25in.csv")[1]


@dataclass(frozen=True)
class Scaling:
    """How a dimensionless dataset was made: ``time = t / time_scale_s``, ``value = v / value_scale``
    for a probe measured in ``si_units``; the labels say it in the dataset's own symbols."""
    time_scale_s: float
    value_scale: float
    si_units: str
    time_label: str
    value_label: str


# Martin & Moyce's column width a = 2.25 in: T = t sqrt(2 g / a), Z = x / a.
MM_A, MM_G = 0.05715, 9.81
MARTIN_MOYCE = Scaling(math.sqrt(MM_A / (2 * MM_G)), MM_A, "m", "T = t sqrt(2g/a)",
                       f"Z = x/a (a = {MM_A} m)")


@dataclass(frozen=True)
class Reference:
    name: str
    title: str
    source: str
    series: dict[str, tuple[str, str, str]]   # series name -> (file column, units, probe type)
    folder: str
    file: str
    time_column: str
    time_units: str = "s"
    scaling: Scaling | None = None

    def load(self, series: str) -> tuple[np.ndarray, np.ndarray]:
        header, data = _read_csv(self.folder, self.file)
        column = self.series[series][0]
        return data[:, header.index(self.time_column)], data[:, header.index(column)]

    def describe(self) -> dict:
        out = {"name": self.name, "title": self.title, "source": self.source,
               "time_units": self.time_units,
               "series": {k: {"units": u, "probe_type": p} for k, (_, u, p) in
                          self.series.items()}}
        if self.scaling is not None:
            sc = self.scaling
            out["scaling"] = {"time_scale_s": sc.time_scale_s, "value_scale": sc.value_scale,
                              "si_units": sc.si_units, "time_label": sc.time_label,
                              "value_label": sc.value_label}
        return out


REFERENCES = {
    r.name: r for r in (
        Reference("spheric_test2", "SPHERIC test 2: 3D dam break on a box (Kleefsman et al. 2005)",
                  "Kleefsman et al., J. Comput. Phys. 206 (2005) 363-393; SPHERIC distribution",
                  {"P2": ("P2_Pa", "Pa", "wall_pressure"), "P5": ("P5_Pa", "Pa", "wall_pressure"),
                   "H2": ("H2_m", "m", "water_height"), "H4": ("H4_m", "m", "water_height")},
                  "spheric_test2", "experiment_P2_P5_H2_H4.csv", "time_s"),
        Reference("spheric_test10", "SPHERIC test 10: sloshing, low filling, sensor 1",
                  "Souto-Iglesias and Botia-Vera, SPHERIC benchmark 10; Delorme et al. 2009",
                  {"sensor1": ("pressure_Pa", "Pa", "wall_pressure")},
                  "spheric_test10", "sensor1_pressure_exp.csv", "time_s"),
        Reference("martin_moyce_1952", "Dam-break surge front, Martin & Moyce (1952)",
                  "Martin and Moyce, Phil. Trans. R. Soc. A 244 (1952) 312-324",
                  {"front": ("Z_over_a", "-", "surge_front")},
                  "martin_moyce_1952", "front_a2.25in.csv", "T_eq_t_sqrt_2g_over_a", "-",
                  MARTIN_MOYCE),
    )
}


def references() -> list[dict]:
    return [r.describe() for r in REFERENCES.values()]
