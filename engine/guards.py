"""Run-time guards beyond the per-particle checks the kernels make (equations.md, "Guards").

The kernels flag, in every step, particles with a non-finite value, a density outside the
allowed range, or a position outside the domain; the driver excludes and counts the latter two.
This module turns those counts, and the mechanical energy, into verdicts:

- *excluded fraction*: more than ``max_excluded_fraction`` of the fluid excluded for density
  means the pressure field has broken down, not that a few particles splashed;
- *exit rate*: fluid leaving the domain faster than ``max_exit_rate`` (fraction of the fluid per
  second, over a sliding window) means the particles are being blown apart;
- *energy growth*: the scheme is dissipative and this engine has no energy source (no moving
  boundaries or inflow), so the fluid's kinetic + gravitational + elastic energy (Tait's
  ``int p / rho^2 d rho``, which an impact stores and gives back) may only fall; growth by more
  than ``max_energy_growth`` of the energy scale ``M (|g| H + c0^2 / 200)`` above its lowest
  value so far is an instability (the c0 term, the kinetic energy of Mach 0.1, gives a scale
  when there is no gravity).

Each check returns ``None`` or the message that ends the run.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from engine.eos import tait_b, tait_internal_energy


class RunGuards:
    def __init__(self, case, n_fluid: int, mass: float):
        g = case.guards
        self.g, self.n_fluid = g, max(n_fluid, 1)
        self.gravity = np.asarray(case.gravity_vector, np.float64)
        self.rho0, self.b_coef = case.fluid.rho0, tait_b(case.c0, case.fluid.rho0)
        self.scale = n_fluid * mass * (case.gravity_magnitude * case.fluid_height()
                                       + case.c0 ** 2 / 200.0)
        self.exits: deque[float] = deque()
        self.energy_min = np.inf
        self.max_growth = 0.0

    def exclusions(self, t: float, reasons: list[str], density_total: int) -> str | None:
        """Account for newly excluded particles (their reasons; ``density_total`` excluded for
        density so far, these included); a message if a limit broke."""
        frac = density_total / self.n_fluid
        if frac > self.g.max_excluded_fraction:
            return (f"excluded fraction: {density_total} fluid particles "
                    f"({100 * frac:.3g} %) left the density range {self.g.density_range[0]:g}-"
                    f"{self.g.density_range[1]:g} kg/m^3, more than "
                    f"{100 * self.g.max_excluded_fraction:g} %")
        window = self.g.exit_window
        self.exits.extend([t] * reasons.count("domain"))
        while self.exits and self.exits[0] < t - window:
            self.exits.popleft()
        rate = len(self.exits) / self.n_fluid / window
        if rate > self.g.max_exit_rate and len(self.exits) > 1:
            return (f"exit rate: {len(self.exits)} fluid particles left the domain in the last "
                    f"{window:g} s ({rate:.3g} of the fluid per second, limit "
                    f"{self.g.max_exit_rate:g})")
        return None

    def total_energy(self, mass: float, pos, vel, rho) -> float:
        """Kinetic + gravitational + elastic energy of the fluid [J, J/m in 2D], on the host."""
        v = np.asarray(vel, np.float64)
        x = np.asarray(pos, np.float64)
        e = tait_internal_energy(np.asarray(rho, np.float64), self.b_coef, self.rho0)
        return float(mass * (0.5 * np.sum(v * v) - np.sum(x @ self.gravity) + np.sum(e)))

    def energy(self, e: float) -> str | None:
        self.energy_min = min(self.energy_min, e)
        growth = (e - self.energy_min) / self.scale
        self.max_growth = max(self.max_growth, growth)
        if growth > self.g.max_energy_growth:
            return (f"energy growth: kinetic + potential + elastic energy rose "
                    f"{100 * growth:.3g} % of its scale above its lowest value, with no energy "
                    f"source (limit {100 * self.g.max_energy_growth:g} %)")
        return None


MACH_LIMIT = 0.3     # beyond it the density errors of weak compressibility (~Ma^2) pass 10 %
THIN_BODY = 0.1      # c0 from a fluid body thinner than this share of the domain height


def run_warnings(case, report) -> list[str]:
    """What a finished run should tell its user beyond the verdict: exclusions, fluid inside
    solids, a flow too fast for its speed of sound, a sound speed taken from a thin body."""
    out = []
    if report.n_excluded:
        reasons = ", ".join(f"{n} for {k}" for k, n in sorted(report.excluded_by_reason.items()))
        out.append(f"{report.n_excluded} fluid particles excluded ({reasons}); see /excluded in "
                   "result.h5")
    if report.inside_solid_max:
        out.append(f"up to {report.inside_solid_max} fluid particles were inside solids after "
                   f"a step (more than {case.guards.inside_depth:g} dp behind a wall's "
                   f"interface; deepest {report.inside_solid_depth_max:.3g} dp)")
    if report.mach_max > MACH_LIMIT:
        out.append(f"the flow reached Mach {report.mach_max:.2f} (|v|max / c0 with c0 = "
                   f"{case.c0:.4g} m/s): above {MACH_LIMIT} the fluid compresses by more than "
                   f"about 10 %, which distorts impact pressures; raise "
                   f"fluid.sound_speed.coefsound or c0")
    return out + case_warnings(case)


def case_warnings(case) -> list[str]:
    """What a case's user should hear before a run (``sph check``, the API's check)."""
    from engine.geometry.meshes import mesh_warnings
    return sound_speed_warnings(case) + mesh_warnings(case)


def sound_speed_warnings(case) -> list[str]:
    """A warning when c0 = coefsound sqrt(g H) took H from fluid thinner than a tenth of the
    domain's height: the water that later falls or sloshes through the domain moves faster
    than that H suggests."""
    s = case.fluid.sound_speed
    if s.c0 is not None or s.depth is not None:
        return []
    lo, hi = case.domain_bounds()
    height = case.fluid_height()
    if height >= THIN_BODY * (hi[-1] - lo[-1]):
        return []
    return [f"c0 = {case.c0:.4g} m/s was derived from a fluid body {height:.4g} m high, less "
            f"than {THIN_BODY:g} of the domain height {hi[-1] - lo[-1]:.4g} m; set "
            "fluid.sound_speed.depth to the largest height water falls or rises through, or c0"]
