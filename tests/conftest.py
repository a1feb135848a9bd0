"""Shared fixtures: seeded random states and parameters for both plants."""

from __future__ import annotations

import os

import numpy as np
import pytest

from nonholo_envs.plants import CraneParams, DiskParams


@pytest.fixture(autouse=True, scope="session")
def _user_zoo(tmp_path_factory):
    """Every test (and the commands it starts) sees an empty user zoo of its own, never the
    developer's (``nonholo ship`` writes there by default)."""
    saved = os.environ.get("NONHOLO_ZOO_DIR")
    os.environ["NONHOLO_ZOO_DIR"] = str(tmp_path_factory.mktemp("user-zoo"))
    yield
    if saved is None:
        os.environ.pop("NONHOLO_ZOO_DIR", None)
    else:
        os.environ["NONHOLO_ZOO_DIR"] = saved


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261213)


def random_disk_states(rng: np.random.Generator, n: int, rotor_rate: float = 50.0):
    """n random disk states (q, qd) away from the sin(theta) = 0 singularity of (2.64)."""
    q = np.column_stack([
        rng.uniform(0.3, np.pi - 0.3, n),
        rng.uniform(-np.pi, np.pi, (n, 4)),
    ])
    qd = np.column_stack([
        rng.uniform(-3, 3, (n, 2)),
        rng.uniform(-10, 10, n),
        rng.uniform(-rotor_rate, rotor_rate, (n, 2)),
    ])
    return q, qd


def random_crane_states(rng: np.random.Generator, n: int):
    """n random crane states (q, qd) inside the physical range (6.18)-(6.19)."""
    q = np.column_stack([
        rng.uniform(-5, 5, n),
        rng.uniform(0.3, 2.0, n),
        rng.uniform(-0.8, 0.8, n),
    ])
    qd = rng.uniform(-1.5, 1.5, (n, 3))
    return q, qd


def random_disk_params(rng: np.random.Generator) -> DiskParams:
    """Section 3.3 parameters scaled at random, with every inertia overridden independently."""
    base = DiskParams()
    f = lambda: float(rng.uniform(0.5, 1.5))  # noqa: E731
    return DiskParams(
        m_D=base.m_D * f(), m_R1=base.m_R1 * f(), m_R2=base.m_R2 * f(), m_o1=base.m_o1 * f(),
        m_o2=base.m_o2 * f(), a=base.a * f(), L11=base.L11 * f(), L12=base.L12 * f(),
        L13=base.L13 * f(), L_o1=base.L_o1 * f(), L_o2=base.L_o2 * f(), g=9.81 * f(),
        I_D1=base.I_D1 * f(), I_D3=base.I_D3 * f(), I_R1=base.I_R1 * f(), I_R3=base.I_R3 * f(),
        I_rotor1=base.I_rotor1 * f(), I_rotor2=base.I_rotor2 * f(),
    )


def random_crane_params(rng: np.random.Generator) -> CraneParams:
    base = CraneParams()
    f = lambda: float(rng.uniform(0.7, 1.3))  # noqa: E731
    return CraneParams(
        M=base.M * f(), m=base.m * f(), m0=base.m0 * f(), m_D=base.m_D * f(),
        l=base.l * float(rng.uniform(1.0, 1.3)), L=base.L * float(rng.uniform(0.7, 1.0)),
        a=base.a * f(), g=9.81 * f(), I_D=base.I_D * f(), I_R=base.I_R * f(),
    )
