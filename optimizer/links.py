"""Link models: path loss, SNR and Shannon capacity of UAV-UE links.

Three models behind one interface, chosen by name (``--model``):

* ``paper``: the paper's Eq. 2, Friis free space plus a constant extra loss
  ``L_obs`` on NLoS links; capacity W log2(1 + SNR) with W = 160 MHz.
* ``itu``: ITU-R P.1411 as ns-3 implements it (:mod:`optimizer.itu`): the LoS
  model on LoS links, NLoS-over-rooftop on the others, attributes from the
  scene by :func:`optimizer.itu.derive_itu_params`.  The UE is the
  transmitter (uplink, as the simulated traffic).
* ``airtime``: the ITU links, then ns-3's MAC: served UEs, the MCS
  IdealWifiManager picks, and DCF airtime sharing (:mod:`optimizer.airtime`).

A UE's coverage region (the paper's sphere) is where its LoS SNR meets the
MCS's required SNR; for ``paper`` that is the ball of radius d_max (Eq. 9).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from . import itu
from scenes import Scene


@dataclass(frozen=True)
class Radio:
    """Radio settings of the paper (Table 2, with paper-notes' 160 MHz reading)."""

    frequency_hz: float = 5.25e9
    bandwidth_hz: float = 160e6
    tx_power_dbm: float = 20.0
    noise_dbm: float = -85.0
    tx_gain_dbi: float = 0.0
    rx_gain_dbi: float = 0.0

    @property
    def budget_db(self) -> float:
        """Largest path loss (dB) that leaves SNR 0 dB."""
        return self.tx_power_dbm + self.tx_gain_dbi + self.rx_gain_dbi - self.noise_dbm

    @property
    def wavelength_m(self) -> float:
        return itu.C_NS3 / self.frequency_hz


def distances(uav: np.ndarray, ues: np.ndarray) -> np.ndarray:
    """(m, n) float: 3D distance from each UAV position (m, 3) to each UE (n, 3)."""
    d = np.asarray(uav, float)[:, None, :] - np.asarray(ues, float)[None, :, :]
    return np.sqrt(np.einsum("mnk,mnk->mn", d, d))


def capacity_mbps(snr_db: np.ndarray, bandwidth_hz: float) -> np.ndarray:
    """Shannon capacity W log2(1 + SNR) in Mbit/s (Eq. 4)."""
    return bandwidth_hz * np.log2(1.0 + 10.0 ** (np.asarray(snr_db) / 10.0)) / 1e6


@dataclass(frozen=True)
class LinkModel:
    """Base: subclasses give the LoS and NLoS path loss; the rest is shared."""

    radio: Radio = field(default_factory=Radio)
    name: str = "base"

    def path_loss_db(self, uav: np.ndarray, ues: np.ndarray, los: np.ndarray) -> np.ndarray:
        """(m, n) float: loss of every link; los (m, n) bool picks the LoS or NLoS formula."""
        raise NotImplementedError

    def los_path_loss_db(self, uav: np.ndarray, ues: np.ndarray) -> np.ndarray:
        return self.path_loss_db(uav, ues, np.ones((len(uav), len(ues)), bool))

    def snr_db(self, uav: np.ndarray, ues: np.ndarray, los: np.ndarray) -> np.ndarray:
        """(m, n) float: SNR (dB) at the UAV of each UE's signal."""
        return self.radio.budget_db - self.path_loss_db(uav, ues, los)

    def covered(self, uav: np.ndarray, ues: np.ndarray, snr_req_db: np.ndarray) -> np.ndarray:
        """(m, n) bool: UAV position inside UE j's coverage region (its LoS SNR >= required)."""
        return self.radio.budget_db - self.los_path_loss_db(uav, ues) >= snr_req_db[None, :] - 1e-9

    def dmax_m(self, snr_req_db: np.ndarray, ues: np.ndarray, z_uav: float) -> np.ndarray:
        """(n,) float: radius of each UE's coverage region for a UAV at height z_uav."""
        raise NotImplementedError

    def describe(self) -> dict:
        d = {"name": self.name}
        d.update(asdict(self.radio))
        return d


@dataclass(frozen=True)
class PaperModel(LinkModel):
    """Eq. 2: Friis free space, times 10^(L_obs/10) on NLoS links."""

    nlos_loss_db: float = 20.0
    name: str = "paper"

    def path_loss_db(self, uav, ues, los):
        fspl = 20.0 * np.log10(4.0 * math.pi * distances(uav, ues) / self.radio.wavelength_m)
        return fspl + np.where(los, 0.0, self.nlos_loss_db)

    def covered(self, uav, ues, snr_req_db):
        r = self.dmax_m(snr_req_db, ues, 0.0)
        return distances(uav, ues) <= r[None, :] * (1.0 + 1e-12)

    def dmax_m(self, snr_req_db, ues, z_uav):
        """Eq. 9 with L_i = 1: the sphere does not depend on the UAV's height."""
        excess = self.radio.budget_db - np.asarray(snr_req_db, float)
        return self.radio.wavelength_m / (4.0 * math.pi) * 10.0 ** (excess / 20.0)

    def describe(self):
        d = super().describe()
        d["nlos_loss_db"] = self.nlos_loss_db
        return d


@dataclass(frozen=True)
class ItuModel(LinkModel):
    """ITU-R P.1411 (ns-3's ItuR1411Los / ItuR1411NlosOverRooftop), UE transmits."""

    params: dict = field(default_factory=dict)
    name: str = "itu"

    @classmethod
    def for_scene(cls, scene: Scene, radio: Radio | None = None) -> "ItuModel":
        return cls(radio=radio or Radio(), params=itu.derive_itu_params(scene))

    def path_loss_db(self, uav, ues, los):
        uav = np.asarray(uav, float)
        ues = np.asarray(ues, float)
        d = distances(uav, ues)
        z_ue = np.broadcast_to(ues[None, :, 2], d.shape)
        z_uav = np.broadcast_to(uav[:, None, 2], d.shape)
        f = self.radio.frequency_hz
        out = itu.los_loss_db(d, z_ue, z_uav, f)
        if not np.all(los):
            a = np.broadcast_to(ues[None, :, :], d.shape + (3,))
            b = np.broadcast_to(uav[:, None, :], d.shape + (3,))
            nlos = itu.nlos_over_rooftop_loss_db(a, b, f, **self.params)
            out = np.where(los, out, nlos)
        return out

    def covered(self, uav, ues, snr_req_db):
        """The LoS loss grows with distance at fixed heights: inside iff d <= d_max(z_uav)."""
        uav = np.asarray(uav, float)
        max_loss = self.radio.budget_db - np.asarray(snr_req_db, float)
        r = itu.los_dmax_m(max_loss[None, :], np.asarray(ues, float)[None, :, 2],
                           uav[:, None, 2], self.radio.frequency_hz)
        return distances(uav, ues) <= r * (1.0 + 1e-12)

    def dmax_m(self, snr_req_db, ues, z_uav):
        max_loss = self.radio.budget_db - np.asarray(snr_req_db, float)
        return itu.los_dmax_m(max_loss, np.asarray(ues, float)[:, 2], z_uav,
                              self.radio.frequency_hz)

    def describe(self):
        d = super().describe()
        d.update(self.params)
        return d


MODELS = ("paper", "itu", "airtime")


def make_model(name: str, scene: Scene, radio: Radio | None = None,
               nlos_loss_db: float = 20.0, calibration=None) -> LinkModel:
    """The link model called ``name`` (one of :data:`MODELS`) for ``scene``.

    ``airtime`` (:mod:`optimizer.airtime`) defaults to ns-3's noise rather than the
    paper's -85 dBm, and takes a calibration (path or object; default: the shipped one).
    """
    if name == "airtime":
        from .airtime import AirtimeModel, Calibration, load_calibration

        cal = calibration if isinstance(calibration, Calibration) else (
            load_calibration(calibration))
        return AirtimeModel.for_scene(scene, radio, calibration=cal)
    radio = radio or Radio()
    if name == "paper":
        return PaperModel(radio=radio, nlos_loss_db=nlos_loss_db)
    if name == "itu":
        return ItuModel.for_scene(scene, radio)
    raise ValueError(f"unknown link model {name!r}; choose one of {', '.join(MODELS)}")
