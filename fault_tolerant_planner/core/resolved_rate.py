"""Compensated resolved-rate law (eq. 16-18, 29), batched over configurations.

Before a lock (all joints healthy) and after it (J replaced by the reduced ^kJ, eq. 2):

    qd = J^+ xd + c (I - J^+ J) grad w,

with J the position Jacobian (r = 3), J^+ = J^T (J J^T)^-1, w = sqrt(det(J J^T)) and grad w its
gradient over the healthy joints (eq. 21-25). The command is affine in c, so the two terms are
kept apart and one evaluation serves every value of c at that configuration. Locked joints get
velocity 0. Units: c in rad^2/(m^3 s), so that c grad w (m^3/rad) is in rad/s.

The paper prints eq. (18) with ``^kJ)^+`` and a dropped bracket; it is read as written here.

Batches are evaluated with the batch on the last axis (see :func:`kinematics.frame_chain`). A
single configuration is evaluated with plain floats by :func:`rate_terms_single`, from code
unrolled once per model and healthy mask; it performs the same floating-point operations in
the same order, less terms that are exactly zero, so it gives the same numbers up to the sign
of zeros (and up to an ulp where numpy's sin and cos differ from the C library's).
"""

from dataclasses import dataclass
import math

import numpy as np

from fault_tolerant_planner.core.arm_model import ArmModel
from fault_tolerant_planner.core.kinematics import (
    chain_axes, chain_constants, frame_chain, workspace)

# Cofactors c_ab (ab = 00, 01, 02, 11, 12, 22) of the Gram matrix g (row-major 3 x 3) as
# g[P] g[Q] - g[R] g[S]: the rows of the adjugate are cross products of rows of g.
_COFACTOR = np.array([4, 5, 1, 8, 2, 0,      # P
                      8, 2, 5, 0, 1, 4,      # Q
                      5, 1, 4, 2, 5, 1,      # R
                      5, 8, 2, 2, 0, 1])     # S
# The full symmetric 3 x 3 inverse from its unique entries (00, 01, 02, 11, 12, 22).
_SYMMETRIC = np.array([0, 1, 2, 1, 3, 4, 2, 4, 5])
# Larger batches are evaluated in chunks of this many configurations, which stay in cache.
_CHUNK = 512


@dataclass(frozen=True)
class RateTerms:
    """The two parts of the compensated command at a batch of configurations.

    :ivar task: J^+ xd zero-padded at the locked joints, shape (..., n), rad/s.
    :ivar null: (I - J^+ J) grad w zero-padded, shape (..., n), m^3/rad; times c (units
        rad^2/(m^3 s)) it is a joint velocity in rad/s.
    :ivar w: (reduced) manipulability, shape (...), m^3; nan where the Jacobian is singular.
    :ivar position: end-effector position p_e(q), shape (..., 3), m.
    """

    task: np.ndarray
    null: np.ndarray
    w: np.ndarray
    position: np.ndarray

    def command(self, c: np.ndarray | float) -> np.ndarray:
        """Joint velocity command task + c * null, shape (..., n), rad/s (eq. 18, 29)."""
        return self.task + np.asarray(c, dtype=float)[..., None] * self.null


def locked_joints(healthy: np.ndarray) -> np.ndarray | None:
    """Return the locked joints of a healthy-joint mask (shape (n,)), or None if none."""
    key = healthy.tobytes()
    if key not in _LOCKED:
        _LOCKED[key] = None if healthy.all() else np.flatnonzero(~healthy)
    return _LOCKED[key]


_LOCKED: dict = {}


def rate_terms_batch_last(model: ArmModel, q: np.ndarray, xd: np.ndarray,
                          healthy: np.ndarray) -> tuple[np.ndarray, ...]:
    """Evaluate the rate terms of B configurations with the batch on the last axis.

    Batches of more than ``_CHUNK`` configurations are evaluated a chunk at a time.

    :param q: joint angles, shape (B, n), rad.
    :param xd: desired velocity, shape (3, B) or (3, 1), m/s.
    :param healthy: healthy-joint mask, shape (n,).
    :return: task (n, B) rad/s, null (n, B) m^3/rad, w (B,) m^3 and p_e (3, B) m.
    """
    if len(q) <= _CHUNK:
        return _rate_terms_chunk(model, q, xd, healthy)
    parts = [_rate_terms_chunk(model, q[start:start + _CHUNK],
                               xd if xd.shape[1] == 1 else xd[:, start:start + _CHUNK], healthy)
             for start in range(0, len(q), _CHUNK)]
    return tuple(np.concatenate(v, axis=-1) for v in zip(*parts))


def _rate_terms_chunk(model: ArmModel, q: np.ndarray, xd: np.ndarray, healthy: np.ndarray
                      ) -> tuple[np.ndarray, ...]:
    """Evaluate :func:`rate_terms_batch_last` on one chunk of configurations."""
    n, batch = q.shape[1], q.shape[0]
    frames = frame_chain(model, q, last_rotation=False,
                         out=workspace('frames', (n + 1, 3, 4, batch)))
    axes, origins, end = chain_axes(model, frames)
    locked = locked_joints(healthy)
    # Per joint [j_l; z_l] and J^+_l with the components extended cyclically to (0, 1, 2, 0, 1),
    # so that x[k + 1] and x[k + 2] of a 3-vector are slices of it.
    stack = workspace('stack', (n, 2, 5, batch))
    lever = workspace('lever', (n, 5, batch))
    pinv = workspace('pinv', (n, 5, batch))
    np.subtract(end, origins, out=lever[:, :3])
    lever[:, 3:] = lever[:, :2]
    stack[:, 1, :3] = axes
    stack[:, 1, 3:] = axes[:, :2]
    axes_x, columns = stack[:, 1], stack[:, 0, :3]
    np.multiply(axes_x[:, 1:4], lever[:, 2:5], out=columns)
    columns -= np.multiply(axes_x[:, 2:5], lever[:, 1:4], out=lever[:, :3])
    if locked is not None:
        columns[locked] = 0.0
    stack[:, 0, 3:] = stack[:, 0, :2]
    gram = np.einsum('lab,lcb->acb', columns, columns).reshape(9, batch)
    factors = gram.take(_COFACTOR, axis=0).reshape(4, 6, batch)
    cofactors = factors[0] * factors[1]
    cofactors -= factors[2] * factors[3]
    det = np.add.reduce(gram[:3] * cofactors[:3], axis=0)
    regular = det > 0
    w = np.sqrt(np.where(regular, det, np.nan))
    if regular.all():
        cofactors /= det
    else:
        with np.errstate(all='ignore'):
            cofactors /= det
    np.einsum('lkb,kab->lab', columns, cofactors.take(_SYMMETRIC, axis=0).reshape(3, 3, batch),
              out=pinv[:, :3])
    pinv[:, 3:] = pinv[:, :2]
    task = np.einsum('lab,ab->lb', pinv[:, :3], xd)
    # dw/dq_i = w (z_i . U_i - j_i . (S_0 - S_i)) with the suffix sums U_i of j_l x J+_l and
    # S_i of z_l x J+_l over l >= i (S_0 - S_i sums l < i).
    sums = stack[:, :, 1:4] * pinv[:, None, 2:5]
    sums -= np.multiply(stack[:, :, 2:5], pinv[:, None, 1:4], out=workspace(
        'products', sums.shape))
    for i in range(n - 2, -1, -1):
        sums[i] += sums[i + 1]
    grad = np.add.reduce(np.multiply(axes, sums[:, 0], out=lever[:, :3]), axis=1)
    prefix = np.subtract(sums[0, 1], sums[:, 1], out=lever[:, :3])
    grad -= np.add.reduce(np.multiply(columns, prefix, out=prefix), axis=1)
    grad *= w
    if locked is not None:
        grad[locked] = 0.0
    jacobian_grad = np.einsum('lab,lb->ab', columns, grad)
    null = grad - np.einsum('lab,ab->lb', pinv[:, :3], jacobian_grad)
    return task, null, w, np.array(end)


def _factor(name: str, value: float) -> str:
    """Source of ``name * value``, written as ``name`` or ``-name`` where that is exact."""
    return name if value == 1.0 else f'-{name}' if value == -1.0 else f'{name} * {value!r}'


def _link_source(constants, i: int) -> dict[str, str]:
    """Source of the entries of link i that are not always zero, keyed by row and column."""
    k = constants.scalar[i][0]
    if constants.standard:
        return {'00': _factor('c', k[0]), '01': _factor('s', k[1]), '02': _factor('s', k[2]),
                '03': _factor('c', k[3]), '10': _factor('s', k[4]), '11': _factor('c', k[5]),
                '12': _factor('c', k[6]), '13': _factor('s', k[7]), '21': repr(k[8]),
                '22': repr(k[9]), '23': repr(k[10])}
    return {'00': _factor('c', k[0]), '01': _factor('s', k[1]), '03': repr(k[2]),
            '10': _factor('s', k[3]), '11': _factor('c', k[4]), '12': repr(k[5]),
            '13': repr(k[6]), '20': _factor('s', k[7]), '21': _factor('c', k[8]),
            '22': repr(k[9]), '23': repr(k[10])}


def _frame_source(constants, n: int) -> list[str]:
    """Source lines of the frame chain of one configuration (see :func:`frame_chain`).

    Leaves the axes and origins in Z{i}_k, O{i}_k and p_e in o0, o1, o2. Frame 1 is link 1;
    after it only the terms that are exactly zero for the model are left out, and the others
    are summed in the order of the chain.
    """
    record = [f'Z{i}_0, Z{i}_1, Z{i}_2, O{i}_0, O{i}_1, O{i}_2 = z0, z1, z2, o0, o1, o2'
              for i in range(n)]
    lines = []
    for i, (_, planar, shifted) in enumerate(constants.scalar):
        theta = float(constants.theta[i])
        angle = f't[{i}]' if theta == 0.0 else f't[{i}] + {theta!r}'
        lines.append(f'c, s = cos({angle}), sin({angle})')
        a = _link_source(constants, i)
        if i == 0:
            if constants.standard:
                lines.append('Z0_0, Z0_1, Z0_2, O0_0, O0_1, O0_2 = 0.0, 0.0, 1.0, 0.0, 0.0, 0.0')
            entry = {**{f'{r}{col}': '0.0' for r in range(3) for col in range(4)}, **a}
            lines += [f'x{r}, y{r}, z{r}, o{r} = '
                      + ', '.join(entry[f'{r}{col}'] for col in range(4)) for r in range(3)]
            if not constants.standard:
                lines.append(record[0])
            continue
        if constants.standard:
            lines.append(record[i])
        used = ['00', '01', '10', '11'] + ([] if planar else ['02', '12', '21', '22']
                                           if constants.standard else ['20', '21', '12', '22'])
        used += ['03', '13', '23'] if shifted else ['23']
        lines.append(', '.join(f'a{e}' for e in used) + ' = ' + ', '.join(a[e] for e in used))
        for r in range(3):
            lines.append(f'o{r} += x{r} * a03 + y{r} * a13 + z{r} * a23' if shifted else
                         f'o{r} += z{r} * a23')
        if i == constants.stop:
            break
        for r in range(3):
            x, y, z = f'x{r}', f'y{r}', f'z{r}'
            if planar:
                lines.append(f'{x}, {y} = {x} * a00 + {y} * a10, {x} * a01 + {y} * a11')
            elif constants.standard:
                lines.append(f'{x}, {y}, {z} = {x} * a00 + {y} * a10, '
                             f'{x} * a01 + {y} * a11 + {z} * a21, '
                             f'{x} * a02 + {y} * a12 + {z} * a22')
            else:
                lines.append(f'{x}, {y}, {z} = {x} * a00 + {y} * a10 + {z} * a20, '
                             f'{x} * a01 + {y} * a11 + {z} * a21, {y} * a12 + {z} * a22')
        if not constants.standard:
            lines.append(record[i])
    if constants.tool is not None:
        t0, t1, t2 = (repr(v) for v in constants.tool)
        lines += [f'o{r} += x{r} * {t0} + y{r} * {t1} + z{r} * {t2}' for r in range(3)]
    return lines


def _kernel_source(constants, mask: list[bool]) -> str:
    """Source of ``kernel(t, e0, e1, e2)``: the rate terms of one configuration in floats.

    ``t`` holds the joint angles q_i (rad) and e the desired velocity (m/s); the kernel
    returns the n task terms, the n null terms, w and p_e as one list, or None where
    det(J J^T) is not positive. The operations and their order are those of
    :func:`rate_terms_batch_last`, less the terms that are exactly zero (locked joints).
    """
    n = len(mask)
    lines = _frame_source(constants, n) + ['g00 = g01 = g02 = g11 = g12 = g22 = 0.0']
    for i in (i for i in range(n) if mask[i]):
        lines += [f'l0, l1, l2 = o0 - O{i}_0, o1 - O{i}_1, o2 - O{i}_2',
                  f'J{i}_0 = Z{i}_1 * l2 - Z{i}_2 * l1',
                  f'J{i}_1 = Z{i}_2 * l0 - Z{i}_0 * l2',
                  f'J{i}_2 = Z{i}_0 * l1 - Z{i}_1 * l0']
        lines += [f'g{a}{b} += J{i}_{a} * J{i}_{b}' for a, b in
                  ('00', '01', '02', '11', '12', '22')]
    lines += ['c00, c01, c02 = g11 * g22 - g12 * g12, g12 * g02 - g01 * g22, '
              'g01 * g12 - g11 * g02',
              'det = g00 * c00 + g01 * c01 + g02 * c02',
              'if not 0.0 < det < inf:', '    return None',
              'i00, i01, i02 = c00 / det, c01 / det, c02 / det',
              'i11, i12 = (g22 * g00 - g02 * g02) / det, (g02 * g01 - g12 * g00) / det',
              'i22 = (g00 * g11 - g01 * g01) / det',
              'u0 = u1 = u2 = v0 = v1 = v2 = 0.0']
    for i in (i for i in reversed(range(n)) if mask[i]):
        j0, j1, j2 = (f'J{i}_{a}' for a in range(3))
        z0, z1, z2 = (f'Z{i}_{a}' for a in range(3))
        r0, r1, r2 = (f'R{i}_{a}' for a in range(3))
        lines += [f'{r0} = {j0} * i00 + {j1} * i01 + {j2} * i02',
                  f'{r1} = {j0} * i01 + {j1} * i11 + {j2} * i12',
                  f'{r2} = {j0} * i02 + {j1} * i12 + {j2} * i22',
                  f'T{i} = {r0} * e0 + {r1} * e1 + {r2} * e2',
                  f'u0 += {j1} * {r2} - {j2} * {r1}', f'u1 += {j2} * {r0} - {j0} * {r2}',
                  f'u2 += {j0} * {r1} - {j1} * {r0}',
                  f'v0 += {z1} * {r2} - {z2} * {r1}', f'v1 += {z2} * {r0} - {z0} * {r2}',
                  f'v2 += {z0} * {r1} - {z1} * {r0}',
                  f'U{i} = {z0} * u0 + {z1} * u1 + {z2} * u2',
                  f'S{i}_0, S{i}_1, S{i}_2 = v0, v1, v2']
    lines += ['w = sqrt(det)', 'k0 = k1 = k2 = 0.0']
    for i in (i for i in range(n) if mask[i]):
        lines.append(f'G{i} = (U{i} - (J{i}_0 * (v0 - S{i}_0) + J{i}_1 * (v1 - S{i}_1) '
                     f'+ J{i}_2 * (v2 - S{i}_2))) * w')
        lines += [f'k{a} += J{i}_{a} * G{i}' for a in range(3)]
    lines += [f'N{i} = G{i} - (R{i}_0 * k0 + R{i}_1 * k1 + R{i}_2 * k2)'
              for i in range(n) if mask[i]]
    values = ([f'T{i}' if mask[i] else '0.0' for i in range(n)]
              + [f'N{i}' if mask[i] else '0.0' for i in range(n)] + ['w', 'o0', 'o1', 'o2'])
    lines.append('return [' + ', '.join(values) + ']')
    return 'def kernel(t, e0, e1, e2):\n' + ''.join(f'    {line}\n' for line in lines)


def _kernel(model: ArmModel, healthy: np.ndarray):
    """Return the compiled :func:`_kernel_source` of ``model`` and ``healthy`` (cached)."""
    constants = chain_constants(model)
    key = healthy.tobytes()
    kernel = constants.kernels.get(key)
    if kernel is None:
        namespace = {'cos': math.cos, 'sin': math.sin, 'sqrt': math.sqrt, 'inf': math.inf}
        source = _kernel_source(constants, healthy.tolist())
        exec(compile(source, f'<rate terms of {model.name}>', 'exec'), namespace)
        kernel = constants.kernels[key] = namespace['kernel']
    return kernel


def rate_terms_single(model: ArmModel, q: np.ndarray, xd: np.ndarray, healthy: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray, np.float64, np.ndarray] | None:
    """Evaluate the rate terms of one configuration in floats, as the batched path does.

    The model's chain is unrolled into straight-line code once per model and healthy mask
    (:func:`_kernel_source`). The cosines and sines come from :mod:`math`; where they differ
    from numpy's by an ulp, the two paths agree to that order.

    :param q: joint angles, shape (n,), rad.  :param xd: desired velocity, shape (3,), m/s.
    :param healthy: healthy-joint mask, shape (n,).
    :return: task (n,) rad/s, null (n,) m^3/rad, w m^3 and p_e (3,) m; None where det(J J^T)
        is not positive (the batched path then gives the nan results).
    """
    values = _kernel(model, healthy)(q.tolist(), *xd.tolist())
    if values is None:
        return None
    values = np.array(values)
    n = len(q)
    return values[:n], values[n:2 * n], values[2 * n], values[2 * n + 1:]


def rate_terms(model: ArmModel, q: np.ndarray, xd: np.ndarray, healthy: np.ndarray
               ) -> RateTerms:
    """Evaluate the resolved-rate terms.

    :param model: the arm.
    :param q: joint angles, shape (..., n), rad.
    :param xd: desired end-effector velocity, shape (..., 3), m/s.
    :param healthy: healthy-joint mask, shape (n,); all True before a lock.
    :return: :class:`RateTerms`; nan where the (reduced) Jacobian is singular.
    """
    q = np.asarray(q, dtype=float)
    xd = np.asarray(xd, dtype=float)
    healthy = np.asarray(healthy, dtype=bool)
    shape, n = q.shape[:-1], q.shape[-1]
    single = None
    if q.ndim == 1 and xd.shape == (3,):
        single = rate_terms_single(model, q, xd, healthy)
        if single is not None:
            return RateTerms(*single)
    elif q.size == n and xd.size == 3:
        single = rate_terms_single(model, q.reshape(n), xd.reshape(3), healthy)
    if xd.shape[:-1] != shape and np.broadcast_shapes(shape, xd.shape[:-1]) != shape:
        # xd has more batch entries than q: only the task term takes the broadcast shape.
        wide = np.broadcast_shapes(shape, xd.shape[:-1])
        terms = rate_terms(model, q, np.zeros(3), healthy)
        return RateTerms(task=rate_terms(model, np.broadcast_to(q, wide + (n,)), xd,
                                         healthy).task,
                         null=terms.null, w=terms.w, position=terms.position)
    if single is not None:
        task, null, w, end = single
    else:
        velocity = xd[:, None] if xd.ndim == 1 else np.broadcast_to(
            xd, shape + (3,)).reshape(-1, 3).T
        task, null, w, end = rate_terms_batch_last(model, q.reshape(-1, n), velocity, healthy)
        task, null, end = (np.ascontiguousarray(v.T) for v in (task, null, end))
    return RateTerms(task=task.reshape(shape + (n,)), null=null.reshape(shape + (n,)),
                     w=np.reshape(w, shape) if shape else w[()],
                     position=end.reshape(shape + (3,)))
