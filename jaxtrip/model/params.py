"""Model parameters: the thesis's Tables 4.1, 4.2 and 7.2 as typed SI defaults.

Each group is a frozen pytree dataclass (see :mod:`jaxtrip.model.pytree`); every numeric field
is a leaf, so any of them can be batched (``vmap``) or differentiated (``grad``). Field
metadata carries the thesis symbol, the SI unit and the validity rule used by
:mod:`jaxtrip.config` before any compute.

Reading notes (see docs/physics.md, "Modelling choices"):

* Table 4.1 swaps the unit labels of K_v and K_t; here K_v is the back-emf constant in
  V*s/rad and K_t the torque constant in N*m/A (same value 3.715).
* n_g = 1:10.5 is stored as 1/10.5: the drum turns 10.5 times slower than the motor.
* Section 4.3 raises the CMC damper to b_c = 1e7 N*s/m for the coupled runs; the hoist-only
  validation (Section 4.1) uses Table 4.1's 5000 N*s/m. The default here is 1e7 because every
  coupled run uses it; ``sweeps/hoist_validation.toml`` sets 5000.
* Table 4.2: A_d is the pipe bore (5" drill pipe, ID ~4.28"); the steel area follows from
  lambda_d / rho_p; the pipe's outer area is A_d + lambda_d / rho_p; the annulus area is
  A_w minus that. The 100 m BHA lies inside L_d = 1600 m (1500 m of drill pipe above it).
* Table 7.2 lists the peak tripping acceleration (0.25 m/s^2) under a misprinted symbol.
* The thesis's well is open hole from the surface. A casing above a shoe depth (not in the
  thesis) is off by default: ``well.casing`` is a static switch, so a run without a casing
  compiles exactly the thesis's two-zone annulus; ``well.A_c`` and ``well.shoe_depth`` are
  leaves (sweepable) that only matter with ``well.casing = true``.
"""
from __future__ import annotations

import math

from .pytree import group, param, pytree_dataclass, static_field

__all__ = [
    "HoistParams", "WellParams", "SensorParams", "ControlParams", "SeaStateParams",
    "TripParams", "SimParams", "MPDParams", "Params", "MODES", "MPD_MODES", "mode_flags", "mode_mpd",
]

#: Tripping modes: name -> (active heave compensation by the drawworks, CMC free).
MODES: dict[str, tuple[float, float]] = {
    "constant": (0.0, 0.0),
    "constant_cmc": (0.0, 1.0),
    "active": (1.0, 0.0),
    "active_cmc": (1.0, 1.0),
    "active_mpd": (1.0, 0.0),
    "constant_mpd": (0.0, 0.0),
}

#: Modes that also turn managed-pressure drilling on (``mpd.on`` = 1; they need ``mpd.rcd``).
MPD_MODES: tuple[str, ...] = ("active_mpd", "constant_mpd")


def mode_mpd(mode: str) -> float:
    """``mpd.on`` of a mode name: 1.0 for the MPD modes, else 0.0."""
    mode_flags(mode)
    return 1.0 if mode in MPD_MODES else 0.0


def mode_flags(mode: str) -> tuple[float, float]:
    """(active, cmc_free) flags of a mode name; raises ``ValueError`` for unknown names."""
    try:
        return MODES[mode]
    except KeyError:
        raise ValueError(f"unknown mode {mode!r}; expected one of {sorted(MODES)}") from None


@pytree_dataclass
class HoistParams:
    """Drawworks, block-and-tackle and crown-mounted compensator (Table 4.1, ch. 2)."""

    R_a: float = param(0.056, plausible=(0.005, 1.0), symbol="R_a", unit="ohm", doc="armature winding resistance", positive=True)
    L_a: float = param(5e-3, plausible=(0.0001, 0.1), symbol="L_a", unit="H", doc="armature winding inductance", positive=True)
    K_v: float = param(3.715, plausible=(0.5, 20.0), symbol="K_v", unit="V*s/rad", doc="back-emf constant (Table 4.1 label swapped)", positive=True)
    K_t: float = param(3.715, plausible=(0.5, 20.0), symbol="K_t", unit="N*m/A", doc="torque constant (Table 4.1 label swapped)", positive=True)
    J_m: float = param(3.35e-6, plausible=(1e-07, 1000.0), symbol="J_m", unit="kg*m^2", doc="rotor moment of inertia", positive=True)
    B_a: float = param(26.53, plausible=(0.0, 1000.0), symbol="B_a", unit="N*m*s/rad", doc="rotational (viscous) damping coefficient", nonneg=True)
    n_g: float = param(1.0 / 10.5, plausible=(0.01, 1.0), symbol="n_g", unit="-", doc="gear ratio drum/motor speed (1:10.5)", positive=True)
    n_lines: int = static_field(12, plausible=(2, 16), symbol="n_l", unit="-", doc="working lines in the block and tackle", positive=True)
    k_c: float = param(3500.0, plausible=(0.0, 10000000.0), symbol="k_c", unit="N/m", doc="CMC spring coefficient", nonneg=True)
    b_c: float = param(1e7, plausible=(0.0, 100000000.0), symbol="b_c", unit="N*s/m", doc="CMC damper coefficient (Section 4.3 value)", nonneg=True)
    cmc_preload: float = param(1.0, symbol="", unit="-", bounds=(0.0, 1.0),
                               doc="fraction of the initial static load (blocks + hook load) carried by the CMC "
                                   "air-spring preload; 1 = the crown starts at its equilibrium")
    mu_s: float = param(0.001, plausible=(0.0, 0.05), symbol="mu_s", unit="-", doc="friction coefficient of the sheave bearings", nonneg=True)
    r_sb: float = param(0.1, plausible=(0.01, 0.5), symbol="r_s,i", unit="m", doc="inner (bearing) radius of the sheaves", positive=True)
    r_s: float = param(1.524, plausible=(0.3, 3.0), symbol="r_s", unit="m", doc="outer radius of the sheaves", positive=True)
    r_dl: float = param(0.022, plausible=(0.01, 0.05), symbol="r_dl", unit="m", doc="radius of the drill line", positive=True)
    lambda_dl: float = param(8.44, plausible=(1.0, 20.0), symbol="lambda_dl", unit="kg/m", doc="mass per unit length of drill line", nonneg=True)
    m_c: float = param(1000.0, plausible=(100.0, 100000.0), symbol="m_c", unit="kg", doc="mass of the crown block", positive=True)
    m_t: float = param(1000.0, plausible=(100.0, 100000.0), symbol="m_t", unit="kg", doc="mass of the travelling block", positive=True)
    m_s: float = param(30.0, plausible=(1.0, 2000.0), symbol="m_s", unit="kg", doc="mass of one sheave", nonneg=True)
    l_d: float = param(2.082, plausible=(0.5, 5.0), symbol="l_d", unit="m", doc="width of the wire drum", positive=True)
    r_d0: float = param(0.8, plausible=(0.2, 2.0), symbol="r_d0", unit="m", doc="radius of the empty drum", positive=True)
    J_d0: float = param(7950.0, plausible=(100.0, 100000.0), symbol="J_d0", unit="kg*m^2", doc="moment of inertia of the empty drum", positive=True)
    spooled0: float = param(410.0, plausible=(0.0, 5000.0), symbol="l_dl(0)", unit="m", nonneg=True,
                            doc="drill line spooled on the drum at t = 0 (not in the thesis; chosen so that "
                                "the 600 V validation run completes layer 2 about 8 s in, as Section 4.1 reports)")
    friction_v_eps: float = param(1e-3, plausible=(1e-05, 0.1), symbol="", unit="rad/s", positive=True,
                                  doc="smoothing width of sgn(omega) in the sheave Coulomb friction (2.25)")


@pytree_dataclass
class WellParams:
    """Drill string, mud and well (Table 4.2, ch. 3)."""

    L_d: float = param(1600.0, plausible=(50.0, 12000.0), symbol="L_d", unit="m", doc="length of the drill string (BHA included)", positive=True)
    L_bha: float = param(100.0, plausible=(5.0, 500.0), symbol="L_BHA", unit="m", doc="length of the BHA (inside L_d)", positive=True)
    L_bb: float = param(40.0, plausible=(0.5, 6000.0), symbol="L_bb", unit="m", doc="distance from the bit to the well bottom at t = 0", positive=True)
    A_d: float = param(9.4e-3, plausible=(0.001, 0.03), symbol="A_d", unit="m^2", doc="pipe bore (inner) cross-section", positive=True)
    A_w: float = param(3.66e-2, plausible=(0.005, 0.8), symbol="A_w", unit="m^2", doc="well (hole) cross-section", positive=True)
    casing: bool = static_field(False,
                                doc="a casing from the surface down to well.shoe_depth (inner cross-section "
                                    "well.A_c; the open hole well.A_w below it); false = open hole from the surface")
    A_c: float = param(math.pi / 4.0 * (8.681 * 0.0254) ** 2, plausible=(0.005, 0.8), symbol="A_c", unit="m^2",
                       positive=True,
                       doc="casing inner cross-section, the annulus' outer wall above the shoe (used with "
                           "well.casing = true; default 9 5/8 in 47 lb/ft casing, ID 8.681 in)")
    shoe_depth: float = param(1000.0, plausible=(10.0, 12000.0), symbol="x_shoe", unit="m", positive=True,
                              doc="depth of the casing shoe below the annulus top, along the string (used with "
                                  "well.casing = true; at most the BHA top, well.L_d - well.L_bha)")
    schematic: str = static_field("", doc="a well schematic (riser, casings, liners, open hole; BHA, heavy-weight and "
                                          "drill pipe sections) as canonical SI JSON, written from the drilling-terms "
                                          "tables (well.casings, well.open_hole, well.string, ...); \"\" = the "
                                          "thesis's one pipe and BHA in one hole")
    A_tfa: float = param(9.4e-3, plausible=(5e-05, 0.05), symbol="A_TFA", unit="m^2", doc="total flow area of the bit nozzles", positive=True)
    C_d: float = param(0.98, plausible=(0.5, 1.0), symbol="C_d", unit="-", doc="discharge coefficient of the bit/float valve", bounds=(1e-3, 1.0))
    mu_w: float = param(0.2, plausible=(0.0, 0.6), symbol="mu_w", unit="-", doc="Coulomb friction coefficient string/wall", nonneg=True)
    theta_d: float = param(0.0, symbol="theta_d", unit="rad", doc="well inclination from vertical", bounds=(0.0, 1.4))
    g: float = param(9.81, plausible=(9.7, 9.9), symbol="g", unit="m/s^2", doc="acceleration of gravity", positive=True)
    lambda_d: float = param(30.0, plausible=(5.0, 150.0), symbol="lambda_d", unit="kg/m", doc="mass per unit length of drill pipe", positive=True)
    m_bha: float = param(12000.0, plausible=(500.0, 200000.0), symbol="m_BHA", unit="kg", doc="mass of the BHA", positive=True)
    rho_d: float = param(1060.0, plausible=(800.0, 2600.0), symbol="rho_d", unit="kg/m^3", doc="density of the mud in the drill string", positive=True)
    rho_a: float = param(1060.0, plausible=(800.0, 2600.0), symbol="rho_a", unit="kg/m^3", doc="density of the mud in the annulus", positive=True)
    rho_bb: float = param(1060.0, plausible=(800.0, 2600.0), symbol="rho_bb", unit="kg/m^3", doc="density of the mud below the bit", positive=True)
    rho_p: float = param(7800.0, plausible=(2500.0, 8900.0), symbol="rho_p", unit="kg/m^3", doc="density of the pipe steel", positive=True)
    beta_d: float = param(1.8e9, plausible=(200000000.0, 3000000000.0), symbol="beta_d", unit="Pa", doc="effective bulk modulus, mud in the string", positive=True)
    beta_a: float = param(1.6e9, plausible=(200000000.0, 3000000000.0), symbol="beta_a", unit="Pa", doc="effective bulk modulus, mud in the annulus", positive=True)
    beta_bb: float = param(1.8e9, plausible=(200000000.0, 3000000000.0), symbol="beta_bb", unit="Pa", doc="effective bulk modulus, mud below the bit", positive=True)
    E: float = param(206.8e9, plausible=(50000000000.0, 220000000000.0), symbol="E", unit="Pa", doc="Young's modulus of the pipe steel", positive=True)
    tau_0: float = param(5.0, plausible=(0.0, 50.0), symbol="tau_0", unit="Pa", doc="Herschel-Bulkley yield point", nonneg=True)
    K_hb: float = param(0.2, plausible=(0.001, 5.0), symbol="K_hb", unit="Pa*s^n", doc="Herschel-Bulkley consistency index (the viscosity for n = 1: \"30 cP\" is taken with well.n_hb = 1)", positive=True)
    n_hb: float = param(0.7, plausible=(0.2, 1.0), symbol="n_hb", unit="-", doc="Herschel-Bulkley flow index", bounds=(0.1, 1.5))
    p_atm: float = param(1e5, plausible=(80000.0, 110000.0), symbol="p_atm", unit="Pa", doc="atmospheric pressure", positive=True)
    p_choke: float = param(0.0, plausible=(0.0, 10000000.0), symbol="", unit="Pa", doc="annulus top back-pressure above atmospheric (choke / MPD); 0 = open to atmosphere", nonneg=True)
    p_vap: float = param(2.3e3, plausible=(0.0, 100000.0), symbol="", unit="Pa", nonneg=True,
                         doc="vapour pressure of the mud (absolute): no liquid cell goes below it (a cavity opens)")
    bore_top: str = static_field("open", choices=("open", "closed", "closed_linear"),
                                 doc="pipe bore top while tripping with the pump off: 'open' to the atmosphere "
                                     "(the level falls as mud drains through the float, air fills the space); "
                                     "'closed' (a vapour cavity opens under the cap instead of tension); "
                                     "'closed_linear' (the thesis's linear-elastic column, which can carry "
                                     "liquid tension: kept only as a named option)")
    friction: str = static_field("api13d", choices=("api13d", "laminar"),
                                 doc="wall-friction law: 'api13d' = exact laminar HB blended smoothly into "
                                     "transitional and turbulent (API RP 13D 2010, Dodge-Metzner); 'laminar' only")

    @property
    def A_steel(self):
        """Steel cross-section lambda_d / rho_p [m^2]."""
        return self.lambda_d / self.rho_p

    @property
    def A_outer(self):
        """Pipe outer cross-section: bore + steel [m^2]."""
        return self.A_d + self.lambda_d / self.rho_p

    @property
    def A_annulus(self):
        """Annulus cross-section: well minus pipe outer area [m^2] (the open hole, below the shoe)."""
        return self.A_w - self.A_outer

    @property
    def A_annulus_cased(self):
        """Annulus cross-section inside the casing: casing minus pipe outer area [m^2] (above
        the shoe; meaningful with ``casing = true``)."""
        return self.A_c - self.A_outer


@pytree_dataclass
class SensorParams:
    """Instruments (ch. 6.1, Table 7.2)."""

    f_mru: float = static_field(10.0, plausible=(1.0, 200.0), symbol="f_mru", unit="Hz", doc="MRU sample rate", positive=True)
    f_hl: float = static_field(4.0, plausible=(1.0, 200.0), symbol="f_hl", unit="Hz", doc="load-cell sample rate", positive=True)
    f_enc: float = static_field(10.0, plausible=(1.0, 1000.0), symbol="f_m", unit="Hz", doc="encoder sample rate", positive=True)
    sigma_mru: float = param(0.01, plausible=(0.0, 0.5), symbol="eta_rig", unit="m/s^2", doc="MRU accelerometer noise std", nonneg=True)
    sigma_hl: float = param(3e3, plausible=(0.0, 100000.0), symbol="eta_hl", unit="N", doc="load-cell noise std", nonneg=True)
    sigma_enc: float = param(0.01, plausible=(0.0, 1.0), symbol="eta_m", unit="rad/s", doc="encoder noise std", nonneg=True)
    k_mru: float = param(1.0, plausible=(0.8, 1.2), symbol="k_rig", unit="-", doc="MRU scale gain", positive=True)
    bias_mru: float = param(0.0, plausible=(-0.5, 0.5), symbol="beta_rig", unit="m/s^2", doc="MRU bias")
    k_hl: float = param(1.0, plausible=(0.8, 1.2), symbol="k_hl", unit="-", doc="load-cell scale gain", positive=True)
    k_enc: float = param(1.0, plausible=(0.8, 1.2), symbol="k_m", unit="-", doc="encoder scale gain", positive=True)
    f_lp_hl: float = param(0.5, plausible=(0.01, 2.0), symbol="f_lp", unit="Hz", positive=True,
                           doc="cutoff of the first-order low-pass on the load cell (the thesis recommends one "
                               "against the ~1 s drill-line oscillation; value chosen here)")


@pytree_dataclass
class ControlParams:
    """Hoisting controller and heave filter (ch. 5, 6.2, Table 7.2)."""

    active: float = param(1.0, symbol="", unit="-", bounds=(0.0, 1.0),
                          doc="1 = controlled hoisting relative to the seabed (MRU + heave filter); 0 = constant hoisting")
    cmc_free: float = param(0.0, symbol="", unit="-", bounds=(0.0, 1.0),
                            doc="1 = crown-mounted compensator free (passive heave compensation on); 0 = locked")
    zeta: float = param(1.0, plausible=(0.3, 3.0), symbol="zeta", unit="-", doc="closed-loop relative damping", positive=True)
    omega_b: float = param(8.0, plausible=(0.5, 30.0), symbol="omega_b", unit="rad/s", doc="closed-loop control bandwidth", positive=True)
    f_c: float = static_field(10.0, plausible=(2.0, 200.0), symbol="f_c", unit="Hz", doc="controller update rate", positive=True)
    P_max: float = param(2.6e6, plausible=(100000.0, 10000000.0), symbol="P_m^max", unit="W", doc="drawworks motor power rating", positive=True)
    u_max: float = param(1000.0, plausible=(100.0, 2000.0), symbol="", unit="V", positive=True,
                         doc="motor voltage limit (not in the thesis; chosen)")
    zeta_hf: float = param(1.0 / math.sqrt(2.0), plausible=(0.3, 2.0), symbol="zeta", unit="-", doc="heave-filter damping (6.5)", positive=True)
    fft_len: int = static_field(512, plausible=(64, 8192), symbol="N", unit="samples", positive=True,
                                doc="MRU samples in the heave filter's FFT buffer (6.8-6.9)")
    t_preroll: float = static_field(60.0, plausible=(0.0, 600.0), symbol="", unit="s",
                                    doc="rig motion simulated before the run starts, to fill the heave-filter buffer")


@pytree_dataclass
class SeaStateParams:
    """Sea state and rig heave (ch. 6.3)."""

    Hs: float = param(6.0, plausible=(0.0, 16.0), symbol="H_s", unit="m", doc="significant wave height", nonneg=True)
    Tp: float = param(12.0, plausible=(3.0, 25.0), symbol="T_p", unit="s", doc="spectral peak period", positive=True)
    n_freq: int = static_field(200, plausible=(50, 5000), symbol="N", unit="-", positive=True, doc="wave components in the superposition (6.12)")
    omega_min: float = static_field(0.2, plausible=(0.05, 1.0), symbol="", unit="rad/s", positive=True, doc="lowest wave frequency")
    omega_max: float = static_field(2.5, plausible=(1.0, 6.0), symbol="", unit="rad/s", positive=True, doc="highest wave frequency")
    rao_file: str = static_field("", doc="CSV of the heave RAO (period or frequency vs amplitude); empty = shipped semi-sub table")


@pytree_dataclass
class TripParams:
    """Tripping reference (6.13-6.14); a trip of ``n_stands`` stands, each followed by
    ``t_connection`` seconds in slips."""

    v_peak: float = param(1.0, plausible=(0.0, 2.5), symbol="v_r^hat", unit="m/s", doc="peak tripping velocity (0 = hold position)", nonneg=True)
    a_peak: float = param(0.25, plausible=(0.01, 1.5), symbol="a_r^hat", unit="m/s^2", doc="peak tripping acceleration", positive=True)
    stand_length: float = param(30.0, plausible=(5.0, 45.0), symbol="L_ds", unit="m", doc="distance tripped (one stand)", positive=True)
    direction: float = param(1.0, symbol="", unit="-", bounds=(-1.0, 1.0), doc="+1 trip out (up), -1 trip in (down)")
    t_start: float = param(2.0, plausible=(0.0, 60.0), symbol="t_0", unit="s", doc="start of the reference (after the thesis's 2 s settle)", nonneg=True)
    n_stands: int = static_field(1, plausible=(1, 200), symbol="K", unit="-", positive=True,
                                 doc="stands pulled one after another (each followed by t_connection in slips)")
    t_connection: float = param(0.0, plausible=(0.0, 900.0), symbol="t_conn", unit="s", nonneg=True,
                                doc="in-slips connection time after each stand (string locked to the rig floor); 0 = no slips")
    remove_stands: bool = static_field(False, doc="take each pulled stand off at its connection: the hook load "
                                                  "(and the parked drive's holding load and the CMC charge) lose one "
                                                  "stand's weight per connection (jaxtrip.model.trip, 'Stands taken "
                                                  "off'); false = the string keeps its pulled stands (thesis)")
    # limits of a designed reference (jaxtrip.model.reference_family); the sigmoid does not read them
    a_max: float = param(0.5, plausible=(0.05, 3.0), symbol="a_r^max", unit="m/s^2", positive=True,
                         doc="largest |acceleration| a designed tripping reference may use")
    j_max: float = param(0.5, plausible=(0.01, 20.0), symbol="j_r^max", unit="m/s^3", positive=True,
                         doc="largest |jerk| a designed tripping reference may use")
    reference_file: str = static_field("", doc="designed tripping reference (a JSON reference file of "
                                              "jaxtrip.model.reference_file, e.g. from `jaxtrip design`) instead "
                                              "of the sigmoid; empty = the sigmoid (6.13-6.14)")


@pytree_dataclass
class SimParams:
    """Numerics and run length."""

    dt: float = static_field(1.0 / 140.0, plausible=(0.0001, 0.02), symbol="Delta t", unit="s", positive=True,
                             doc="plant time step (1/140 s: 14 steps per 10 Hz control tick, Courant 0.78)")
    n_cells: int = static_field(32, plausible=(8, 512), symbol="", unit="-", positive=True,
                                doc="hydraulic cells along the string length (pipe zone + shoulder cell + BHA zone)")
    n_bha_cells: int = static_field(2, plausible=(1, 64), symbol="", unit="-", positive=True,
                                    doc="hydraulic cells below the BHA shoulder cell; the zone lengths stay traced "
                                        "(L_d and L_BHA sweepable), the counts are structural")
    n_bb_cells: int = static_field(1, plausible=(1, 256), symbol="", unit="-", positive=True,
                                   doc="mud cells in the open hole below the bit (1 = the one lumped below-bit "
                                       "volume of the thesis; more: a column of equal cells over the traced "
                                       "well.L_bb to the well bottom)")
    duration: float = static_field(50.0, plausible=(1.0, 36000.0), symbol="", unit="s", positive=True, doc="simulated time after t = 0")
    x_watch: float = param(0.0, plausible=(0.0, 12000.0), symbol="", unit="m", nonneg=True,
                           doc="a watch point in the hole below the bit, m along the hole from the annulus top "
                               "(with sim.n_bb_cells > 1): the metrics p_watch_min_rel / p_watch_max_rel are the "
                               "extreme pressure deviations of the cell holding it (the bit cell at or above the "
                               "bit; a trip plan watches the casing shoe)")
    t_record: float = param(1e9, plausible=(1.0, 1e9), symbol="", unit="s", positive=True,
                            doc="end of the recorded run: the metrics cover 0 <= t <= t_record (default 1e9 s: "
                                "the whole simulated run). A trip plan sets each speed's own trip end here, so "
                                "the speeds share one compiled sim.duration")
    dtype: str = static_field("float32", choices=("float32", "float64"), doc="floating-point precision")
    u_hoist: float = param(600.0, plausible=(-1000.0, 1000.0), symbol="u", unit="V", doc="constant motor voltage for open-loop runs (Sections 4.1, 4.3)")
    F_hl_const: float = param(2000.0 * 9.81, plausible=(0.0, 10000000.0), symbol="F_hl", unit="N", doc="constant hook load for the hoist-only run (2 t)", nonneg=True)
    heave_amp: float = param(5.0, plausible=(0.0, 10.0), symbol="", unit="m", doc="sinusoidal heave amplitude for validation runs", nonneg=True)
    heave_period: float = param(10.0, plausible=(3.0, 25.0), symbol="", unit="s", doc="sinusoidal heave period for validation runs", positive=True)


@pytree_dataclass
class MPDParams:
    """Managed-pressure drilling topside (issue 16; :mod:`jaxtrip.model.mpd`): a rotating
    control device (RCD) sealing the annulus, a choke manifold volume, a choke valve with an
    actuator, a back-pressure pump (BPP), and the choke-pressure controller. Off by default:
    ``rcd`` is a static switch, so a run without it compiles exactly the open annulus top."""

    rcd: bool = static_field(False, doc="a rotating control device is installed: compiles the MPD hardware; it "
                                        "seals the annulus in the MPD modes (active_mpd, constant_mpd need it)")
    on: float = param(0.0, symbol="", unit="-", bounds=(0.0, 1.0),
                      doc="1 = MPD on (annulus sealed, top at the manifold pressure); set by the mode")
    controller: str = static_field("pi", choices=("pi", "manual"),
                                   doc="'pi': the choke-pressure controller; 'manual': choke held at "
                                       "mpd.o_manual, pump at mpd.q_bpp0 (tests, a fixed choke)")
    backflow: bool = static_field(False, doc="the choke's outlet line is full of mud at p_atm (a trip tank) and "
                                             "passes back-flow into the manifold; false = it drains (no back-flow)")
    p_rcd_max: float = param(35e5, plausible=(5e5, 1e8), symbol="p_RCD", unit="Pa", positive=True,
                             doc="pressure rating of the RCD (gauge); the setpoint stays below mpd.sp_cap of it, the relief valve "
                                 "opens at mpd.p_prv")
    p_prv: float = param(33e5, plausible=(1e5, 1e8), symbol="p_PRV", unit="Pa", positive=True,
                         doc="set pressure of the manifold's relief valve (gauge; at most mpd.p_rcd_max)")
    K_prv: float = param(2e-7, plausible=(0.0, 1e-5), symbol="K_PRV", unit="m^3/(s*Pa)", nonneg=True,
                         doc="relief valve flow per Pa above its set pressure (0.02 m^3/s at 1 bar over; 0 = "
                             "no relief valve)")
    p_sp: float = param(17e5, plausible=(0.0, 5e6), symbol="p_c,sp", unit="Pa", nonneg=True,
                        doc="static choke-pressure target (gauge, added to well.p_choke in the MPD modes)")
    V_m: float = param(0.2, plausible=(0.01, 5.0), symbol="V_m", unit="m^3", positive=True,
                       doc="mud volume of the choke manifold and the lines from the RCD")
    beta_m: float = param(1.5e9, plausible=(2e8, 3e9), symbol="beta_m", unit="Pa", positive=True,
                          doc="effective bulk modulus of the manifold volume (mud, hoses, steel)")
    K_c: float = param(4e-5, plausible=(1e-6, 1e-2), symbol="K_c", unit="m^3/(s*Pa^0.5)", positive=True,
                       doc="choke flow coefficient: q = K_c z sqrt(p_c - p_atm) (0.04 m^3/s at 10 bar fully open)")
    dp_reg: float = param(5e3, plausible=(1.0, 1e5), symbol="dp_r", unit="Pa", positive=True,
                          doc="pressure scale of the regularised root near zero choke pressure "
                              "(laminar below it; 0.25 % off the square root at 10 dp_r)")
    tau_c: float = param(0.3, plausible=(0.01, 10.0), symbol="tau_c", unit="s", positive=True,
                         doc="first-order lag of the choke actuator")
    r_c: float = param(0.5, plausible=(0.01, 20.0), symbol="", unit="1/s", positive=True,
                       doc="stroke-rate limit of the choke (fraction of full stroke per second)")
    o_manual: float = param(1.0, symbol="", unit="-", bounds=(0.0, 1.0),
                            doc="choke opening held by mpd.controller = 'manual' (1 = fully open)")
    q_bpp_max: float = param(0.025, plausible=(0.001, 0.1), symbol="q_bpp^max", unit="m^3/s", positive=True,
                             doc="back-pressure pump rating")
    q_bpp0: float = param(0.008, plausible=(0.0, 0.1), symbol="q_bpp,0", unit="m^3/s", nonneg=True,
                          doc="base pump rate the choke regulates (at most mpd.q_bpp_max); the manual rate")
    tau_bpp: float = param(0.5, plausible=(0.01, 10.0), symbol="tau_bpp", unit="s", positive=True,
                           doc="first-order lag of the back-pressure pump's rate (drive and pump inertia)")
    dq_bpp_max: float = param(0.02, plausible=(1e-4, 1.0), symbol="", unit="m^3/s^2", positive=True,
                              doc="rate limit of the back-pressure pump")
    o_min: float = param(0.02, symbol="", unit="-", bounds=(0.0, 1.0),
                         doc="smallest opening the controller commands before it raises the pump (split range)")
    sp_cap: float = param(0.9, symbol="", unit="-", bounds=(0.0, 0.95),
                          doc="the setpoint's cap as a fraction of mpd.p_rcd_max (the choke pressure overshoots it "
                              "in fast surges; the override opens the choke above 0.95 of the rating)")
    o_max: float = param(0.9, symbol="", unit="-", bounds=(0.0, 1.0),
                         doc="largest opening the controller commands before it lowers the pump (split range)")
    f_pc: float = static_field(20.0, plausible=(1.0, 200.0), symbol="", unit="Hz", positive=True,
                               doc="choke-pressure sensor sample rate")
    sigma_pc: float = param(5e3, plausible=(0.0, 1e5), symbol="eta_pc", unit="Pa", nonneg=True,
                            doc="choke-pressure sensor noise std")
    Kp: float = param(3e-8, plausible=(0.0, 1e-6), symbol="K_p,c", unit="m^3/(s*Pa)", nonneg=True,
                      doc="proportional gain of the choke-pressure loop (flow demand per Pa of error)")
    Ki: float = param(5e-9, plausible=(0.0, 1e-5), symbol="K_i,c", unit="m^3/(s^2*Pa)", nonneg=True,
                      doc="integral gain of the choke-pressure loop")
    k_aw: float = param(2.0, plausible=(0.0, 100.0), symbol="", unit="1/s", nonneg=True,
                        doc="back-calculation anti-windup rate on the choke and pump limits")
    k_sw: float = param(2.2e6, plausible=(0.0, 1e7), symbol="k_sw", unit="Pa*s/m", nonneg=True,
                        doc="swab model: setpoint raise per m/s of upward heave the string follows (in slips, or "
                            "left by the compensation); the open top's in-slips slope is 15-25 bar per m/s at Hs 8 m")
    k_sg: float = param(2e6, plausible=(0.0, 1e7), symbol="k_sg", unit="Pa*s/m", nonneg=True,
                        doc="surge model: setpoint drop per m/s of downward heave the string follows (float "
                            "valve shut: the whole outer area displaces; the open top's slope is about 29 bar per m/s)")
    k_st: float = param(9e5, plausible=(0.0, 1e7), symbol="k_st", unit="Pa*s/m", nonneg=True,
                        doc="steady swab/surge model: setpoint raise per m/s of the trip plan's upward reference "
                            "velocity (default: the calm-sea steady swab at 1 m/s, 8.3-9.7 bar, open top)")
    t_lead: float = param(1.4, plausible=(0.0, 5.0), symbol="t_lead", unit="s", nonneg=True,
                          doc="preview of the setpoint: the plan and the heave are taken this far ahead (the bit "
                              "sees the choke pressure 1.3 s later with gain 1.07, identified in slips at Hs 8 m, "
                              "plus the choke's 0.3 s tracking lag, less p_bh's 0.45 s lag behind the heave)")
    A_ff: float = param(3.85e-3, plausible=(0.0, 0.05), symbol="A_ff", unit="m^2", nonneg=True,
                        doc="flow feed-forward: annulus outflow estimate -A_ff v (the pipe steel area; the "
                            "measured outflow is the closed-end area's, 0.013 m^2, but that gain tracked worse)")
    C_ff: float = param(0.0, plausible=(0.0, 1e-6), symbol="C_ff", unit="m^3/Pa", nonneg=True,
                        doc="flow feed-forward: compliance charged at the setpoint's rate (about the "
                            "annulus and below-bit volumes over their bulk moduli)")


@pytree_dataclass
class Params:
    """All parameters of one scenario."""

    hoist: HoistParams = group(HoistParams)
    well: WellParams = group(WellParams)
    sensors: SensorParams = group(SensorParams)
    control: ControlParams = group(ControlParams)
    waves: SeaStateParams = group(SeaStateParams)
    trip: TripParams = group(TripParams)
    sim: SimParams = group(SimParams)
    mpd: MPDParams = group(MPDParams)
