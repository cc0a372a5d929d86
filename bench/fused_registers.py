"""Registers, spills and shared memory of the fused Pallas SIREN kernels, with no GPU.

Not a test. Issue 8: ``bench/fit_fused.py`` ran 1.5-1.95x slower than XLA on the card, and its
time rose with block rows and fell with warps, as a register-bound kernel's would. On the device
machine the resource report could not be read (2026-12-16, 4059688: JAX 0.11.2's XLA dumps no PTX there
and Nsight Compute crashes under Python). This reads it here instead:

1. the two Pallas kernels of ``inrjax.inr.fused_siren.sine_dense`` (forward, and the VJP's
   backward) are lowered for ``cuda`` on the CPU, and the Triton IR that Pallas hands to XLA is
   taken from the lowering;
2. the standalone Triton compiler (the ``triton`` wheel, a benchmark-only dependency: ``pip
   install triton``; it bundles ``ptxas``) compiles that IR for ``sm_90`` (H100/H200) with the
   same ``num_warps`` / ``num_stages``;
3. ``ptxas -v`` reports each kernel's registers, stack and spill bytes; the PTX is searched for
   Hopper's ``wgmma`` (asynchronous warpgroup MMA) against the older ``mma.sync``.

The counts are those of the installed Triton's pass pipeline, not of the one built into XLA on
the card, so read them as close, not exact.

    python bench/fused_registers.py --block-rows 16,64,128 --num-warps 4,8 [--json out.json]
"""

from __future__ import annotations

import argparse
import itertools
import json
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import jax
import jax.numpy as jnp

from inrjax.inr import fused_siren

KERNELS = ("forward", "backward")  # lowering order: the forward kernel, then the VJP's


def _ints(s: str) -> list[int]:
    return [int(v) for v in s.split(",") if v]


def triton_ir(block_rows: int, num_warps: int, block_k: int, num_stages: int, width: int, batch: int) -> list[str]:
    """The Triton IR (MLIR text, no debug locations) of the forward and backward kernels of one
    bf16 ``[batch, width] x [width, width]`` hidden layer, as Pallas lowers them for ``cuda``."""
    from jax._src.pallas.triton import pallas_call_registration as registration

    modules = []
    lower = registration.lowering.lower_jaxpr_to_triton_module

    def capture(*args, **kwargs):
        out = lower(*args, **kwargs)
        modules.append(out.module.operation.get_asm(enable_debug_info=False))
        return out

    rows = batch // block_rows * block_rows
    x = jax.ShapeDtypeStruct((rows, width), jnp.bfloat16)
    w = jax.ShapeDtypeStruct((width, width), jnp.float32)
    b = jax.ShapeDtypeStruct((width,), jnp.float32)

    def loss(x, w, b):
        y = fused_siren.sine_dense(x, w, b, 30.0, block_rows=block_rows, block_k=block_k, num_warps=num_warps,
                                   num_stages=num_stages, interpret=False)
        return jnp.sum(y.astype(jnp.float32))

    registration.lowering.lower_jaxpr_to_triton_module = capture
    try:
        jax.jit(jax.grad(loss, argnums=(0, 1))).trace(x, w, b).lower(lowering_platforms=("cuda",))
    finally:
        registration.lowering.lower_jaxpr_to_triton_module = lower
    if len(modules) != len(KERNELS):
        raise RuntimeError(f"expected {len(KERNELS)} Triton kernels in the lowering, got {len(modules)}")
    return modules


def resources(ir_text: str, num_warps: int, num_stages: int, capability: int, tmp: Path) -> dict:
    """Compile one kernel's Triton IR and read ``ptxas -v``: registers, spill bytes, stack, shared
    memory (bytes) and the counts of ``wgmma`` / ``mma.sync`` instructions in its PTX."""
    import triton
    from triton.backends.compiler import GPUTarget

    src = tmp / "kernel.ttir"
    src.write_text(ir_text)
    kernel = triton.compile(str(src), target=GPUTarget("cuda", capability, 32),
                            options={"num_warps": num_warps, "num_stages": num_stages})
    ptx = kernel.asm["ptx"]
    (tmp / "kernel.ptx").write_text(ptx)
    ptxas = Path(triton.__file__).parent / "backends" / "nvidia" / "bin" / "ptxas"
    arch = f"sm_{capability}a" if capability == 90 else f"sm_{capability}"
    log = subprocess.run([str(ptxas), "-v", f"-arch={arch}", str(tmp / "kernel.ptx"), "-o", str(tmp / "k.cubin")],
                         capture_output=True, text=True, check=True).stderr

    def grab(pattern: str) -> int:
        m = re.search(pattern, log)
        return int(m.group(1)) if m else -1

    return {
        "registers": grab(r"Used (\d+) registers"), "spill_stores": grab(r"(\d+) bytes spill stores"),
        "spill_loads": grab(r"(\d+) bytes spill loads"), "stack": grab(r"(\d+) bytes stack frame"),
        "shared": int(kernel.metadata.shared), "wgmma": ptx.count("wgmma.mma_async"),
        "mma_sync": ptx.count("mma.sync"),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--block-rows", default="16,64,128")
    ap.add_argument("--num-warps", default="4,8")
    ap.add_argument("--block-k", type=int, default=64)
    ap.add_argument("--num-stages", type=int, default=2)
    ap.add_argument("--width", type=int, default=256, help="hidden width (the paper's 256)")
    ap.add_argument("--batch", type=int, default=43556, help="points (the 256^2 slice's fan)")
    ap.add_argument("--capability", type=int, default=90, help="compute capability (90: H100/H200)")
    ap.add_argument("--json", type=Path)
    a = ap.parse_args(argv)
    try:
        import triton
    except ImportError:
        print("fused_registers: needs the triton wheel (pip install triton; a benchmark-only dependency)")
        return 2
    print(f"Pallas lowering of jax {jax.__version__}, compiled by triton {triton.__version__} for sm_{a.capability}; "
          f"bf16 layer {a.width} x {a.width}, block_k {a.block_k}, {a.num_stages} stages")
    print(f"{'kernel':>8} {'rows':>5} {'warps':>5} {'regs':>5} {'spill st':>9} {'spill ld':>9} {'stack':>6} "
          f"{'shared KB':>9} {'wgmma':>6} {'mma.sync':>8}")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for br, nw in itertools.product(_ints(a.block_rows), _ints(a.num_warps)):
            for name, ir in zip(KERNELS, triton_ir(br, nw, a.block_k, a.num_stages, a.width, a.batch)):
                r = {"kernel": name, "block_rows": br, "num_warps": nw,
                     **resources(ir, nw, a.num_stages, a.capability, Path(tmp))}
                rows.append(r)
                print(f"{name:>8} {br:>5} {nw:>5} {r['registers']:>5} {r['spill_stores']:>9} {r['spill_loads']:>9} "
                      f"{r['stack']:>6} {r['shared'] / 1024:>9.0f} {r['wgmma']:>6} {r['mma_sync']:>8}")
    if a.json:
        a.json.write_text(json.dumps({"jax": jax.__version__, "triton": triton.__version__, "rows": rows}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
