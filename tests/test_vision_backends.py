"""Optional detectors fail with a message that says what to install or set."""
from __future__ import annotations

import importlib.util

import numpy as np
import pytest

from vision.detect import detect_vehicles
from vision.errors import BackendUnavailable

IMG = np.zeros((20, 20, 3), np.uint8)


def test_yolo_needs_weights():
    with pytest.raises(BackendUnavailable) as e:
        detect_vehicles(IMG, "yolo")
    assert "--weights" in e.value.fix


def test_yolo_weights_must_exist(tmp_path):
    with pytest.raises(BackendUnavailable) as e:
        detect_vehicles(IMG, "yolo", weights=str(tmp_path / "none.pt"))
    assert "none.pt" in str(e.value)


@pytest.mark.skipif(importlib.util.find_spec("ultralytics") is not None,
                    reason="ultralytics is installed")
def test_yolo_without_package_says_pip_install(tmp_path):
    w = tmp_path / "model.pt"
    w.write_bytes(b"not used")
    with pytest.raises(BackendUnavailable) as e:
        detect_vehicles(IMG, "yolo", weights=str(w))
    assert "pip install ultralytics" in e.value.fix


def test_roboflow_needs_a_key(monkeypatch):
    monkeypatch.delenv("ROBOFLOW_API_KEY", raising=False)
    with pytest.raises(BackendUnavailable) as e:
        detect_vehicles(IMG, "roboflow")
    assert "ROBOFLOW_API_KEY" in e.value.fix


@pytest.mark.skipif(importlib.util.find_spec("inference_sdk") is not None,
                    reason="inference-sdk is installed")
def test_roboflow_without_package_says_pip_install(monkeypatch):
    monkeypatch.setenv("ROBOFLOW_API_KEY", "dummy")
    with pytest.raises(BackendUnavailable) as e:
        detect_vehicles(IMG, "roboflow")
    assert "pip install inference-sdk" in e.value.fix


def test_unknown_backend():
    with pytest.raises(BackendUnavailable) as e:
        detect_vehicles(IMG, "magic")
    assert "classical" in e.value.fix
