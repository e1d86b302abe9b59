"""The tape's layout and its interpreter: :func:`run_tape` runs inside the dynamics kernel.

Tape layout (int64 ``code``): a header of :data:`H_SIZE` words (registers used, number of
inputs and outputs, offset of the first instruction, offset of the data in the float array
the tape runs on), one ``(register, binding)`` pair per input and per output (``binding`` is
free for the caller: :mod:`flightsim.core.params` puts the kernel signal or destination there),
then the instructions, each an opcode and its operands.

:mod:`flightsim.daveml.tape` compiles DAVE-ML models to tapes; registers are float64 or complex128
(complex-step derivatives), every decision taken on the real part.
"""

from __future__ import annotations

import math

import numpy as np
from flightsim.daveml.complex_math import atan2 as _atan2
from flightsim.jit import numba

__all__ = ["run_tape", "instruction_length"]

# --- header ---------------------------------------------------------------------------------------
H_NREG = 0  # registers the tape uses
H_NIN = 1  # number of inputs
H_NOUT = 2  # number of outputs
H_START = 3  # offset of the first instruction in code
H_DBASE = 4  # offset of the tape's data in the float array it runs on
H_SIZE = 5

# --- opcodes (operands: d destination register, a, b, c source registers, k data index) --------
OP_CONST = 1  # d k            d = data[k]
OP_COPY = 2  # d a             d = a
OP_NEG = 3  # d a              d = -a
OP_ADD = 4  # d a b
OP_SUB = 5  # d a b
OP_MUL = 6  # d a b
OP_DIV = 7  # d a b
OP_POW = 8  # d a b            integer-valued real exponents by repeated multiplication
OP_ABS = 9  # d a              a if a.real >= 0 else -a
OP_SIN = 10  # d a
OP_COS = 11  # d a
OP_LT = 12  # d a b            1.0 if a.real < b.real else 0.0
OP_GT = 13
OP_LE = 14
OP_GE = 15
OP_EQ = 16
OP_NE = 17
OP_SELECT = 18  # d c a b      a if c.real != 0 (or NaN) else b
OP_LIMIT = 19  # d a klo khi   a limited to [data[klo], data[khi]]
OP_AXIS = 20  # di dt x kbp n klo khi flags: segment index (as a number) and fraction of x on
#               the n breakpoints data[kbp:kbp+n] (their inverse widths follow them); x limited
#               to [data[klo], data[khi]] first; flags bit 0/1: extrapolate below/above
OP_TABLE = 21  # d nd kv (ri rt stride up) * nd: multilinear interpolation of data[kv:...]
OP_ATAN2 = 22  # d a b          atan2(a, b): a the y (the F-16 navigator's order), b the x
_POW_INT_MAX = 64

# ----------------------------------------------------------------------------- interpreter


@numba.njit(cache=True, inline="always", error_model="numpy")
def _ipow(a, n):
    """a ** n for an integer n by repeated multiplication (negative bases, complex-safe)."""
    m = n if n >= 0 else -n
    if m == 0:
        return a * 0.0 + 1.0
    r = a
    for _ in range(m - 1):
        r = r * a
    if n < 0:
        if r == 0:  # IEEE: 0 ** -n is inf (a complex division by zero raises in numba)
            return r * 0.0 + math.inf
        return 1.0 / r
    return r


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def run_tape(code, data, regs):
    """Execute a tape's instructions on ``regs`` (float64 or complex128), in place.

    The caller writes the input registers first (``code[H_SIZE + 2 i]``) and reads the output
    registers after. ``data`` holds the tape's numbers from ``code[H_DBASE]`` on. Nothing is
    allocated.
    """
    db = code[H_DBASE]
    pc = code[H_START]
    end = code.shape[0]
    while pc < end:
        op = code[pc]
        if op == OP_MUL:
            regs[code[pc + 1]] = regs[code[pc + 2]] * regs[code[pc + 3]]
            pc += 4
        elif op == OP_ADD:
            regs[code[pc + 1]] = regs[code[pc + 2]] + regs[code[pc + 3]]
            pc += 4
        elif op == OP_TABLE:
            nd = code[pc + 2]
            kv = db + code[pc + 3]
            if nd == 1:
                tt = regs[code[pc + 5]]
                base = kv + int(regs[code[pc + 4]].real) * code[pc + 6]
                c0 = data[base]
                val = c0 + tt * (data[base + code[pc + 7]] - c0)
            elif nd == 2:
                t0 = regs[code[pc + 5]]
                u0 = code[pc + 7]
                t1 = regs[code[pc + 9]]
                u1 = code[pc + 11]
                base = (kv + int(regs[code[pc + 4]].real) * code[pc + 6]
                        + int(regs[code[pc + 8]].real) * code[pc + 10])
                c0 = data[base]
                c1 = data[base + u0]
                v0 = c0 + t1 * (data[base + u1] - c0)
                v1 = c1 + t1 * (data[base + u0 + u1] - c1)
                val = v0 + t0 * (v1 - v0)
            else:  # weighted sum over the 2^nd corners, first axis the most significant bit
                base = kv
                for k in range(nd):
                    base += int(regs[code[pc + 4 + 4 * k]].real) * code[pc + 6 + 4 * k]
                val = regs[code[pc + 5]] * 0.0
                for bits in range(1 << nd):
                    w = val * 0.0 + 1.0
                    off = base
                    for k in range(nd):
                        tt = regs[code[pc + 5 + 4 * k]]
                        if (bits >> (nd - 1 - k)) & 1:
                            w = w * tt
                            off += code[pc + 7 + 4 * k]
                        else:
                            w = w * (1.0 - tt)
                    if w != 0.0:
                        val = val + w * data[off]
            regs[code[pc + 1]] = val
            pc += 4 + 4 * nd
        elif op == OP_AXIS:
            x = regs[code[pc + 3]]
            kbp = db + code[pc + 4]
            n = code[pc + 5]
            xlo = data[db + code[pc + 6]]
            xhi = data[db + code[pc + 7]]
            flags = code[pc + 8]
            xr = x.real
            di = code[pc + 1]
            dt = code[pc + 2]
            if xr < xlo:  # through a register: a constant of x's type, even for x = -inf
                regs[dt] = xlo
                x = regs[dt]
                xr = xlo
            elif xr > xhi:
                regs[dt] = xhi
                x = regs[dt]
                xr = xhi
            if n == 1:
                regs[di] = 0.0
                regs[dt] = 0.0
            else:
                ia = 0
                ib = n
                while ia < ib:  # bisect_right on the breakpoints
                    mid = (ia + ib) >> 1
                    if xr < data[kbp + mid]:
                        ib = mid
                    else:
                        ia = mid + 1
                seg = ia - 1
                if seg < 0:
                    seg = 0
                elif seg > n - 2:
                    seg = n - 2
                frac = (x - data[kbp + seg]) * data[kbp + n + seg]
                fr = frac.real
                regs[di] = seg
                if fr < 0.0 and (flags & 1) == 0:
                    regs[dt] = 0.0
                elif fr > 1.0 and (flags & 2) == 0:
                    regs[dt] = 1.0
                else:
                    regs[dt] = frac
            pc += 9
        elif op == OP_CONST:
            regs[code[pc + 1]] = data[db + code[pc + 2]]
            pc += 3
        elif op == OP_SUB:
            regs[code[pc + 1]] = regs[code[pc + 2]] - regs[code[pc + 3]]
            pc += 4
        elif op == OP_DIV:
            den = regs[code[pc + 3]]
            if den == 0:  # IEEE inf or nan, as the float path gives: complex division raises
                regs[code[pc + 1]] = regs[code[pc + 2]] * math.inf
            else:
                regs[code[pc + 1]] = regs[code[pc + 2]] / den
            pc += 4
        elif op == OP_NEG:
            regs[code[pc + 1]] = -regs[code[pc + 2]]
            pc += 3
        elif op == OP_COPY:
            regs[code[pc + 1]] = regs[code[pc + 2]]
            pc += 3
        elif op == OP_ABS:
            z = regs[code[pc + 2]]
            regs[code[pc + 1]] = z if z.real >= 0.0 else -z
            pc += 3
        elif op == OP_POW:
            z = regs[code[pc + 2]]
            e = regs[code[pc + 3]]
            er = e.real
            if e.imag == 0.0 and er == math.floor(er) and abs(er) <= _POW_INT_MAX:
                regs[code[pc + 1]] = _ipow(z, int(er))
            elif z == 0 and er < 0.0:  # IEEE inf (complex 0 ** negative raises)
                regs[code[pc + 1]] = z * 0.0 + math.inf
            else:
                regs[code[pc + 1]] = z ** e
            pc += 4
        elif op == OP_SIN:
            regs[code[pc + 1]] = np.sin(regs[code[pc + 2]])
            pc += 3
        elif op == OP_ATAN2:
            regs[code[pc + 1]] = _atan2(regs[code[pc + 2]], regs[code[pc + 3]])
            pc += 4
        elif op == OP_COS:
            regs[code[pc + 1]] = np.cos(regs[code[pc + 2]])
            pc += 3
        elif op == OP_SELECT:
            c = regs[code[pc + 2]].real
            if c != 0.0 or c != c:
                regs[code[pc + 1]] = regs[code[pc + 3]]
            else:
                regs[code[pc + 1]] = regs[code[pc + 4]]
            pc += 5
        elif op == OP_LIMIT:
            z = regs[code[pc + 2]]
            zlo = data[db + code[pc + 3]]
            zhi = data[db + code[pc + 4]]
            if z.real < zlo:
                regs[code[pc + 1]] = zlo
            elif z.real > zhi:
                regs[code[pc + 1]] = zhi
            else:
                regs[code[pc + 1]] = z
            pc += 5
        elif op >= OP_LT and op <= OP_NE:
            ar = regs[code[pc + 2]].real
            br = regs[code[pc + 3]].real
            if op == OP_LT:
                ok = ar < br
            elif op == OP_GT:
                ok = ar > br
            elif op == OP_LE:
                ok = ar <= br
            elif op == OP_GE:
                ok = ar >= br
            elif op == OP_EQ:
                ok = ar == br
            else:
                ok = ar != br
            regs[code[pc + 1]] = 1.0 if ok else 0.0
            pc += 4
        else:  # not produced by compile_tape: stop with NaN outputs rather than run off
            nout = code[H_NOUT]
            base = H_SIZE + 2 * code[H_NIN]
            for j in range(nout):
                regs[code[base + 2 * j]] = np.nan
            return


def instruction_length(op: int, code: np.ndarray, pc: int) -> int:
    """Words of the instruction with opcode ``op`` at ``code[pc]``."""
    if op == OP_TABLE:
        return 4 + 4 * int(code[pc + 2])
    if op == OP_AXIS:
        return 9
    if op in (OP_SELECT, OP_LIMIT):
        return 5
    if op in (OP_CONST, OP_COPY, OP_NEG, OP_ABS, OP_SIN, OP_COS):
        return 3
    return 4
