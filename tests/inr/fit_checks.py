"""Checks several fit tests share: seeds vmapped in one program equal their separate fits, and a fit
stopped after two chunks resumes from its checkpoints to the uninterrupted parameters."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from inrjax.inr.loop import run_fit
from inrjax.io.checkpoints import CheckpointStore


def vmapped_seeds_equal_separate_fits(fit, data, hyper, seeds: int = 2) -> list:
    """Fit ``seeds`` seeds separately and as one vmapped cohort; assert the parameters agree (float32
    rounding of the batched program: rtol 2e-4, atol 2e-5). Returns each separate fit's parameters."""
    keys = [jax.random.PRNGKey(s) for s in range(seeds)]
    singles = [run_fit(fit, data, k, hyper, progress=False)[0].params for k in keys]
    stack = lambda *xs: jnp.stack(xs)  # noqa: E731
    st, _ = run_fit(fit, jax.tree.map(stack, *[data] * seeds), jnp.stack(keys), jax.tree.map(stack, *[hyper] * seeds),
                    cohort=True, progress=False)
    for v in range(seeds):
        jax.tree.map(lambda x, y: np.testing.assert_allclose(x[v], y, rtol=2e-4, atol=2e-5), st.params, singles[v])
    return singles


def resume_is_exact(fit, data, hyper, directory, fingerprint: dict, want_params) -> None:
    """Stop seed 0's fit after two chunks, resume it from ``directory``, assert it ends at ``want_params``
    (the same program on the same device: atol 1e-6)."""
    key = jax.random.PRNGKey(0)
    store = lambda: CheckpointStore(directory, fingerprint)  # noqa: E731
    run_fit(fit, data, key, hyper, progress=False, checkpoints=store(), stop_after_chunks=2)
    got, _ = run_fit(fit, data, key, hyper, progress=False, checkpoints=store())
    jax.tree.map(lambda x, y: np.testing.assert_allclose(x, y, rtol=0, atol=1e-6), got.params, want_params)
