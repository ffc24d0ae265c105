"""The batched matrix exponential and ZOH of the sampled checks (tsmdob.robust.discretise)
against scipy.linalg.expm (one matrix at a time) and python-control's c2d."""

import control
import numpy as np
import pytest
import scipy.linalg as sl

from tsmdob.params.joints import planar_wrist
from tsmdob.robust.discretise import expm_batch, zoh_batch
from tsmdob.robust.joints import joint_linear_model, joint_plants, joint_uncertainty


def test_the_batched_exponential_is_scipys_over_norms_that_need_different_squarings():
    rng = np.random.default_rng(5)
    M = rng.standard_normal((60, 9, 9)) * np.geomspace(1e-3, 30.0, 60)[:, None, None]
    M[7] = 0.0  # exp(0) = I
    got = expm_batch(M)
    for m, e in zip(M, got, strict=True):
        ref = sl.expm(m)
        assert np.abs(e - ref).max() <= 1e-12 * np.abs(ref).max()
    assert np.abs(got[7] - np.eye(9)).max() <= 4e-16  # LAPACK divides through its reciprocal pivot
    assert expm_batch(M[3]).shape == (9, 9)  # one matrix as well as a stack


def test_the_zoh_of_the_joint_chains_is_scipys_and_python_controls():
    params = planar_wrist()
    sets = joint_plants(joint_uncertainty(), 5)[:: 500]
    for lin in ("frictionless", "sticking"):
        models = [joint_linear_model(params, f, lin) for f in sets]
        A, B = np.array([m[0] for m in models]), np.array([m[1] for m in models])
        Ad, Bd = zoh_batch(A, B, 1e-3)
        for j, (a, b) in enumerate(zip(A, B, strict=True)):
            n, m = b.shape
            E = sl.expm(np.block([[a, b], [np.zeros((m, n + m))]]) * 1e-3)
            assert np.abs(Ad[j] - E[:n, :n]).max() <= 1e-12 * np.abs(E[:n, :n]).max()
            assert np.abs(Bd[j] - E[:n, n:]).max() <= 1e-12 * np.abs(E[:n, n:]).max()
        d = control.c2d(control.ss(A[0], B[0], np.eye(A.shape[1]), 0), 1e-3, "zoh")
        assert np.allclose(Ad[0], d.A, rtol=1e-10, atol=1e-13 * np.abs(d.A).max())
        assert np.allclose(Bd[0], d.B, rtol=1e-10, atol=1e-13 * np.abs(d.B).max())


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="stack of square matrices"):
        expm_batch(np.zeros((3, 2, 4)))
    with pytest.raises(ValueError, match="must be finite"):
        expm_batch(np.full((2, 2), np.nan))
    with pytest.raises(ValueError, match=r"A must be \(N, n, n\) and B \(N, n, m\)"):
        zoh_batch(np.zeros((2, 3, 3)), np.zeros((3, 3, 1)), 1e-3)
