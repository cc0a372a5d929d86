"""A SIREN hidden layer ``sin(omega0 (x W + b))`` as one Pallas kernel, forward and backward.

Why hand-written: XLA runs each hidden layer of :mod:`inrjax.inr.siren` as a cuBLAS gemm with
the DEFAULT epilogue followed by separate elementwise fusions (bias, sine; in the backward the
cosine), because it cannot fuse a sine into a cuBLAS gemm. So every pre-activation ``z``
[N, 256] is written to HBM by the gemm and read back by the fusion, forward and backward. On the
H100 a bf16 paper-model step (batch 43,556, PE L=10 + SIREN 6 x 256) takes 1.066 ms, of which
the 16 gemms are 0.597 ms, the sines and cosines 0.21 ms and the other elementwise work 0.22 ms
(docs/bench-history.md, "Issue 8, where a bf16 paper-model step goes"). A 256-wide bf16 gemm does
128 FLOP a byte, below the H100's ~300 FLOP/byte ridge, so these layers are bound by bytes
moved, not by FLOPs; every round trip of ``z`` through HBM that a kernel saves is time saved.

Here the forward kernel computes, per block of ``block_rows`` rows, ``z = x W + b`` in float32
registers and writes only ``h = sin(omega0 z)``: it reads x and writes h once (``z`` never
reaches HBM). The backward kernel recomputes ``z`` from the saved ``x`` (the forward stores no
``z`` and no cosine), forms ``dz = g omega0 cos(omega0 z)`` and writes ``dz`` (needed for
``dW = x^T dz``) and ``dx = dz W^T``: it reads x and g and writes dz and dx, where XLA's
program reads and writes z, the cosine's input and output and dz through separate kernels.
``dW`` and ``db`` are plain jnp (a cuBLAS gemm and a reduction, float32 accumulation).

Numerics follow the Flax path (``nn.Dense(dtype=...)`` then the float32 sine): ``x`` and ``W``
in the compute dtype (``x.dtype``), float32 accumulation, the product rounded to the compute
dtype, the bias (rounded to it) added and the sum rounded again, as Flax's bf16 ``dot`` and
``+ bias`` do; then ``sin(omega0 z)`` in float32, stored in the compute dtype. For float32 the
roundings are no-ops. On the Triton backend a float32 in-kernel dot at default precision runs
on TF32 tensor cores (``jax/_src/pallas/triton/lowering.py``: DEFAULT is a TF32 precision), the
precision the benchmarks give XLA's float32 path (``jax_default_matmul_precision=tensorfloat32``).

Tiling: the grid runs over row blocks; each block sees the whole ``W`` [K, F] and ``b`` (the
BlockSpecs), and the kernel loops over K in chunks of ``block_k`` (reading ``x[:, k]`` and
``W[k, :]`` from global memory), so Triton can pipeline the chunk loads (``num_stages``) and no
more than a ``[block_k, F]`` slab of W has to sit in shared memory at once (a whole 256 x 256
float32 W is 256 KiB, over the H100's 227 KiB per block). Triton wants every block dimension a
power of two, so K, F, ``block_rows`` and ``block_k`` must be.

The whole field with its hidden layers in this kernel: :func:`inrjax.inr.fused_apply.make_fused_apply`.
"""

from __future__ import annotations

import dataclasses
import functools
import warnings

import jax
import jax.numpy as jnp
from jax.experimental import pallas as pl


def _triton_compiler_params(num_warps: int, num_stages: int):
    """The Triton backend's compiler params: ``jax.experimental.pallas.triton.CompilerParams``
    (its name in the installed 0.10.2 and in the current JAX docs), else the older
    ``jax.experimental.pallas.gpu.TritonCompilerParams``. Passing them also picks the Triton
    backend over Mosaic GPU. If neither imports, ``None`` (Pallas' default GPU backend, default
    warps) with a warning, so a ``num_warps`` sweep does not silently measure nothing."""
    try:
        from jax.experimental.pallas import triton as pltriton

        cls = pltriton.CompilerParams
    except (ImportError, AttributeError):
        try:
            from jax.experimental.pallas import gpu as plgpu_old

            cls = plgpu_old.TritonCompilerParams
        except (ImportError, AttributeError):
            warnings.warn(f"fused_siren: no Triton CompilerParams in jax {jax.__version__}; "
                          "num_warps/num_stages ignored", stacklevel=3)
            return None
    return cls(num_warps=num_warps, num_stages=num_stages)


def _is_pow2(n: int) -> bool:
    return n > 0 and n & (n - 1) == 0


@dataclasses.dataclass(frozen=True)
class _Tiling:
    """Static settings of one ``sine_dense`` (hashable: the custom VJP's non-diff argument)."""

    omega0: float
    block_rows: int
    block_k: int
    num_warps: int
    num_stages: int
    interpret: bool


def _preactivation(x_ref, w_ref, b_ref, block_k: int) -> jnp.ndarray:
    """``z = x W + b`` of one row block, float32 ``[block_rows, F]``, rounded as Flax rounds it."""
    rows, k = x_ref.shape
    f = w_ref.shape[1]
    dt = x_ref.dtype

    def body(i, acc):
        ks = pl.ds(pl.multiple_of(i * block_k, block_k), block_k)
        return acc + jnp.dot(x_ref[:, ks], w_ref[ks, :], preferred_element_type=jnp.float32)

    acc = jax.lax.fori_loop(0, k // block_k, body, jnp.zeros((rows, f), jnp.float32))
    # Flax: the dot's output is rounded to the compute dtype, then + bias in that dtype.
    z = acc.astype(dt).astype(jnp.float32) + b_ref[...].astype(jnp.float32)
    return z.astype(dt).astype(jnp.float32)


def _forward_kernel(x_ref, w_ref, b_ref, h_ref, *, omega0: float, block_k: int):
    z = _preactivation(x_ref, w_ref, b_ref, block_k)
    h_ref[...] = jnp.sin(omega0 * z).astype(h_ref.dtype)


def _backward_kernel(x_ref, w_ref, wt_ref, b_ref, g_ref, dz_ref, dx_ref, *, omega0: float, block_k: int):
    z = _preactivation(x_ref, w_ref, b_ref, block_k)
    dz = (omega0 * (g_ref[...].astype(jnp.float32) * jnp.cos(omega0 * z))).astype(dz_ref.dtype)
    dz_ref[...] = dz
    k = dx_ref.shape[1]

    def body(j, carry):
        # dx[:, j] = dz W^T[:, j]: W^T comes precomputed (wt), so the dot needs no transpose
        ks = pl.ds(pl.multiple_of(j * block_k, block_k), block_k)
        dx_ref[:, ks] = jnp.dot(dz, wt_ref[:, ks], preferred_element_type=jnp.float32).astype(dx_ref.dtype)
        return carry

    jax.lax.fori_loop(0, k // block_k, body, 0)


def _rows(block_rows: int, width: int) -> pl.BlockSpec:
    """Row block ``i`` of a ``[rows, width]`` array."""
    return pl.BlockSpec((block_rows, width), lambda i: (i, 0))


def _whole(shape: tuple[int, int]) -> pl.BlockSpec:
    """The whole 2-D array in every block."""
    return pl.BlockSpec(shape, lambda i: (0, 0))


def _call(kernel, t: _Tiling, rows: int, in_specs, outs, name: str):
    """``pallas_call`` over ``rows // block_rows`` row blocks; ``outs``: ``[(dtype, width)]`` of
    the ``[rows, width]`` outputs, each blocked by rows."""
    return pl.pallas_call(
        kernel,
        out_shape=[jax.ShapeDtypeStruct((rows, w), d) for d, w in outs],
        grid=(rows // t.block_rows,),
        in_specs=in_specs,
        out_specs=[_rows(t.block_rows, w) for _, w in outs],
        interpret=t.interpret,
        compiler_params=None if t.interpret else _triton_compiler_params(t.num_warps, t.num_stages),
        name=name,
    )


def pad_rows(a: jnp.ndarray, rows: int) -> jnp.ndarray:
    """``a [n, ...]`` padded with zero rows to ``rows`` (returned as is when it has them)."""
    return a if a.shape[0] == rows else jnp.pad(a, ((0, rows - a.shape[0]), (0, 0)))


def padded_rows(n: int, block_rows: int) -> int:
    """``n`` rounded up to a multiple of ``block_rows``."""
    return -(-n // block_rows) * block_rows


def _forward(t: _Tiling, x, w, b):
    n, k = x.shape
    f = w.shape[1]
    dt = x.dtype
    rows = padded_rows(n, t.block_rows)
    kernel = functools.partial(_forward_kernel, omega0=t.omega0, block_k=t.block_k)
    call = _call(kernel, t, rows, [_rows(t.block_rows, k), _whole((k, f)), _whole((1, f))], [(dt, f)],
                 "sine_dense_forward")
    (h,) = call(pad_rows(x, rows), w.astype(dt), b.astype(dt).reshape(1, f))
    return h[:n]


@functools.partial(jax.custom_vjp, nondiff_argnums=(0,))
def _sine_dense(t: _Tiling, x, w, b):
    return _forward(t, x, w, b)


def _sine_dense_fwd(t: _Tiling, x, w, b):
    return _forward(t, x, w, b), (x, w, b)  # no z, no cosine: the backward recomputes them


def _sine_dense_bwd(t: _Tiling, res, g):
    x, w, b = res
    n, k = x.shape
    f = w.shape[1]
    dt = x.dtype
    rows = padded_rows(n, t.block_rows)
    # padded rows get g = 0, so their dz is 0 and they add nothing to dW or db
    xp, gp = pad_rows(x, rows), pad_rows(g.astype(dt), rows)
    wc = w.astype(dt)
    kernel = functools.partial(_backward_kernel, omega0=t.omega0, block_k=t.block_k)
    br = t.block_rows
    call = _call(kernel, t, rows, [_rows(br, k), _whole((k, f)), _whole((f, k)), _whole((1, f)), _rows(br, f)],
                 [(dt, f), (dt, k)], "sine_dense_backward")
    dz, dx = call(xp, wc, wc.T, b.astype(dt).reshape(1, f), gp)
    dw = jax.lax.dot_general(xp, dz, (((0,), (0,)), ((), ())), preferred_element_type=jnp.float32)
    db = jnp.sum(dz, axis=0, dtype=jnp.float32)
    return dx[:n], dw.astype(w.dtype), db.astype(b.dtype)


_sine_dense.defvjp(_sine_dense_fwd, _sine_dense_bwd)


def sine_dense(x: jnp.ndarray, w: jnp.ndarray, b: jnp.ndarray, omega0: float, *, block_rows: int = 128,
               block_k: int = 64, num_warps: int = 8, num_stages: int = 2,
               interpret: bool | None = None) -> jnp.ndarray:
    """``sin(omega0 (x w + b))`` of a row batch in one Pallas kernel (and one for its VJP).

    Args:
      x: ``[N, K]`` inputs in the compute dtype (float32 or bfloat16); any N (padded to a
        multiple of ``block_rows`` inside, the padding sliced off).
      w: ``[K, F]`` kernel, b: ``[F]`` bias, in the parameters' dtype (float32); cast to the
        compute dtype for the product, their gradients come back in their own dtype with
        float32 accumulation.
      omega0: SIREN frequency (30 for the paper's hidden layers).
      block_rows: rows per grid block (power of two).
      block_k: chunk of the contraction per in-kernel step (power of two; ``min(block_k, K)``).
      num_warps, num_stages: Triton's warps per block and software-pipelining stages (GPU only).
      interpret: run the kernels in Pallas' interpreter; default: when the backend is not a GPU.
    Returns:
      ``[N, F]`` in the compute dtype.
    Raises:
      ValueError: on shapes that do not chain or sizes that are not powers of two.
    """
    if x.ndim != 2 or w.ndim != 2 or b.ndim != 1 or x.shape[1] != w.shape[0] or b.shape[0] != w.shape[1]:
        raise ValueError(f"sine_dense: need x [N, K], w [K, F], b [F]; got x {x.shape}, w {w.shape}, b {b.shape}")
    k, f = w.shape
    block_k = min(block_k, k)
    for name, v in (("K", k), ("F", f), ("block_rows", block_rows), ("block_k", block_k)):
        if not _is_pow2(v):  # Triton's tensors must have power-of-two sizes; checked on CPU too
            raise ValueError(f"sine_dense: {name} = {v} must be a power of two (x {x.shape}, w {w.shape})")
    if not jnp.issubdtype(x.dtype, jnp.floating):
        raise ValueError(f"sine_dense: x must be floating (the compute dtype), got {x.dtype}")
    if interpret is None:
        interpret = jax.default_backend() != "gpu"
    t = _Tiling(float(omega0), int(block_rows), int(block_k), int(num_warps), int(num_stages), bool(interpret))
    return _sine_dense(t, x, w, b)


__all__ = ["pad_rows", "padded_rows", "sine_dense"]
