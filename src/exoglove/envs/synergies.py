"""Synergistic action representation (SAR, Berg, Caggiano & Kumar, RSS 2023) for the 39 MyoHand muscles.

MyoSuite ships synergies extracted from its hand-manipulation policies
(``myosuite/agents/SAR_pretrained/manipulation``: scikit-learn PCA 39→20, FastICA 20×20 and a
MinMaxScaler to [−1, 1], joblib files). A policy with the synergy action space outputs 20 synergy
activations and 39 raw muscle actions; the muscles receive SAR's blend
``φ · SAR⁻¹(synergies) + (1 − φ) · raw`` (φ = 0.66 in SAR), in the same [−1, 1] muscle-action units
as the plain action space (then MyoSuite's sigmoid). The three inverse transforms are affine, so they
are evaluated once, with scikit-learn's own ``inverse_transform``, into one matrix and offset.
"""

from __future__ import annotations

import functools
import importlib.util
import warnings
from pathlib import Path

import numpy as np

from exoglove.errors import UserError

#: The pretrained manipulation synergies inside the pinned MyoSuite.
SAR_FILES = ("normalizer.pkl", "ica.pkl", "pca.pkl")


def sar_folder() -> Path:
    """MyoSuite's pretrained manipulation SAR (found without importing MyoSuite, which prints its
    banner on standard output and would break ``--json`` output)."""
    return Path(importlib.util.find_spec("myosuite").origin).parent / "agents" / "SAR_pretrained" / "manipulation"


@functools.cache
def synergy_map(folder: Path | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``(W, b)`` with ``muscles = synergies @ W + b``: SAR's normaliser, ICA and PCA inverses
    composed (W: (n_synergies, 39))."""
    import joblib

    folder = folder or sar_folder()
    missing = [name for name in SAR_FILES if not (folder / name).is_file()]
    if missing:
        raise UserError(f"{folder}: SAR synergies incomplete (missing {', '.join(missing)}); they ship with myosuite 2.12.2")
    with warnings.catch_warnings():  # saved with an older scikit-learn; these transforms are stable across versions
        warnings.simplefilter("ignore")
        scaler, ica, pca = (joblib.load(folder / name) for name in SAR_FILES)

    def inverse(synergies: np.ndarray) -> np.ndarray:
        return pca.inverse_transform(ica.inverse_transform(scaler.inverse_transform(synergies)))

    n_synergies = pca.components_.shape[0]
    offset = inverse(np.zeros((1, n_synergies)))[0]
    return inverse(np.eye(n_synergies)) - offset, offset


def blend_muscle_actions(synergies: np.ndarray, raw: np.ndarray, phi: float) -> np.ndarray:
    """SAR's muscle action: ``φ · SAR⁻¹(synergies) + (1 − φ) · raw``, clipped to [−1, 1]."""
    weights, offset = synergy_map()
    return np.clip(phi * (synergies @ weights + offset) + (1.0 - phi) * raw, -1.0, 1.0)
