"""The optimiser's radio numbers against ns-3 itself (cppyy bindings, fixture ``ns``).

* optimizer.itu reproduces ItuR1411Los and ItuR1411NlosOverRooftop within
  0.01 dB over a grid of positions that visits every branch of the models;
* optimizer.mcs.SNR_REQ_LINEAR are ns-3's IdealWifiManager thresholds: the
  SNR at which TableBasedErrorRateModel reaches BER 1e-6 (CalculateSnr) for
  VHT MCS 0-9, 160 MHz, 800 ns GI, 1 spatial stream.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from optimizer import itu, mcs
from optimizer.links import Radio
from scenes import SCENES_DIR, load_scene

TOL_DB = 0.01


@pytest.fixture(scope="module")
def porto():
    return load_scene(SCENES_DIR / "porto.json")


def _mobility(ns, p):
    m = ns.CreateObject("ConstantPositionMobilityModel")
    m.SetPosition(ns.Vector(float(p[0]), float(p[1]), float(p[2])))
    return m


def _positions(params):
    """UE antennas and UAV positions that cross every branch of both models."""
    roof = params["rooftop_level_m"]
    ues = [(47.6, 71.3, 1.5), (9.3, 33.1, 1.5), (95.2, 61.4, 3.0), (50.0, 50.0, 0.5)]
    zs = [roof - 6.0, roof - 1.5, roof - 0.5, roof, roof + 0.4, roof + 2.0,
          25.0, 40.0, 70.0, 100.0]
    uavs = [(x, y, z) for x, y, z in itertools.product((5.0, 35.0, 65.0, 95.0),
                                                     (5.0, 50.0, 95.0), zs)]
    return ues, uavs


def test_itu_los_matches_ns3(ns, porto):
    f = Radio().frequency_hz
    model = ns.CreateObject("ItuR1411LosPropagationLossModel")
    model.SetAttribute("Frequency", ns.DoubleValue(f))
    ues, uavs = _positions(itu.derive_itu_params(porto))
    worst = 0.0
    for ue in ues:
        a = _mobility(ns, ue)
        for uav in uavs:
            b = _mobility(ns, uav)
            want = model.GetLoss(a, b)
            d = float(np.linalg.norm(np.subtract(ue, uav)))
            got = float(itu.los_loss_db(d, ue[2], uav[2], f))
            worst = max(worst, abs(got - want))
    assert worst < TOL_DB


def test_itu_nlos_over_rooftop_matches_ns3(ns, porto):
    f = Radio().frequency_hz
    p = itu.derive_itu_params(porto)
    model = ns.CreateObject("ItuR1411NlosOverRooftopPropagationLossModel")
    model.SetAttribute("Frequency", ns.DoubleValue(f))
    model.SetAttribute("Environment", ns.StringValue(p["environment"]))
    model.SetAttribute("CitySize", ns.StringValue(p["city_size"]))
    model.SetAttribute("RooftopLevel", ns.DoubleValue(p["rooftop_level_m"]))
    model.SetAttribute("StreetsOrientation", ns.DoubleValue(p["street_orientation_deg"]))
    model.SetAttribute("StreetsWidth", ns.DoubleValue(p["street_width_m"]))
    model.SetAttribute("BuildingsExtend", ns.DoubleValue(p["buildings_extend_m"]))
    model.SetAttribute("BuildingSeparation", ns.DoubleValue(p["building_separation_m"]))
    ues, uavs = _positions(p)
    lam = 299792458.0 / f
    roof = p["rooftop_level_m"]
    worst = 0.0
    checked = 0
    branches = set()
    for ue, uav in itertools.product(ues, uavs):
        for a, b in ((ue, uav), (uav, ue)):       # the model is not symmetric (kd uses a.z)
            want = model.GetLoss(_mobility(ns, a), _mobility(ns, b))
            got = float(itu.nlos_over_rooftop_loss_db(np.array(a), np.array(b), f, **p))
            if np.isnan(want):
                assert np.isnan(got)
                continue
            worst = max(worst, abs(got - want))
            checked += 1
            hb = max(a[2], b[2])
            d = float(np.linalg.norm(np.subtract(a, b)))
            ds = lam * d * d / (hb - roof) ** 2 if hb != roof else np.inf
            branches.add((ds < p["buildings_extend_m"],
                          "level" if abs(hb - roof) < 1 else ("above" if hb > roof else "below")))
    assert checked > 0.9 * 2 * len(ues) * len(uavs)
    assert len(branches) == 6, branches           # both Lmsd formulas, all three Qm cases
    assert worst < TOL_DB


def test_mcs_thresholds_are_ns3_ideal_wifi_manager_thresholds(ns):
    erm = ns.CreateObject("TableBasedErrorRateModel")
    got = []
    for m in range(10):
        tx = ns.WifiTxVector()
        tx.SetMode(ns.VhtPhy.GetVhtMcs(m))
        tx.SetChannelWidth(160)
        tx.SetGuardInterval(800)
        tx.SetNss(1)
        got.append(erm.CalculateSnr(tx, 1e-6))    # IdealWifiManager's BerThreshold default
    assert got == pytest.approx(list(mcs.SNR_REQ_LINEAR), rel=1e-9)
