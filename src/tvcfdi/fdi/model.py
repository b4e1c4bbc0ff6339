"""FDI synthesis models: :class:`FDIModel` and :func:`fdimodset`."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TypeAlias

import control as ct
import numpy as np

from tvcfdi.lti.ss import as_ss

#: Input (or output) selection: one index or name, or a sequence of them.
InputSpec: TypeAlias = "int | np.integer | str | Sequence[int | np.integer | str] | np.ndarray"


@dataclass
class FDIModel:
    """A plant with partitioned inputs ``[u d f w aux]``.

    Attributes
    ----------
    sys : control.StateSpace
        Realisation with inputs ordered ``[u d f w aux]`` and the plant outputs.
    controls, disturbances, faults, noise, aux : list of int
        Column indices of each group in ``sys`` inputs.

    Examples
    --------
    >>> import control as ct
    >>> m = fdimodset(ct.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]]), controls=[0], faults_sen=[0])
    >>> m.fault_names, m.output_names
    (['f_y[0]'], ['y[0]'])
    """

    sys: ct.StateSpace
    controls: list[int] = field(default_factory=list)
    disturbances: list[int] = field(default_factory=list)
    faults: list[int] = field(default_factory=list)
    noise: list[int] = field(default_factory=list)
    aux: list[int] = field(default_factory=list)

    @property
    def fault_names(self) -> list[str]:
        """Names of the fault inputs."""
        return [self.sys.input_labels[i] for i in self.faults]

    @property
    def output_names(self) -> list[str]:
        """Names of the measured outputs."""
        return list(self.sys.output_labels)

    @property
    def control_names(self) -> list[str]:
        """Names of the control inputs."""
        return [self.sys.input_labels[i] for i in self.controls]

    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(A, B, C, D)`` as float arrays."""
        s = self.sys
        A, B, C, D = (np.asarray(x, dtype=float) for x in (s.A, s.B, s.C, s.D))
        return A, B, C, D

    @property
    def dt(self) -> float | bool | None:
        """Sampling time (0 for continuous time)."""
        return self.sys.dt


def _resolve(spec: InputSpec | None, labels: Sequence[str], what: str) -> list[int]:
    if spec is None:
        return []
    items: Sequence[int | np.integer | str] = (
        [spec] if isinstance(spec, int | np.integer | str) else list(spec))
    out: list[int] = []
    for item in items:
        if isinstance(item, str):
            if item not in labels:
                raise ValueError(f"unknown {what} name {item!r}; available: {list(labels)}")
            out.append(list(labels).index(item))
        else:
            k = int(item)
            if not 0 <= k < len(labels):
                raise ValueError(f"{what} index {k} out of range 0..{len(labels) - 1}")
            out.append(k)
    if len(set(out)) != len(out):
        raise ValueError(f"repeated {what} in {spec!r}")
    return out


def fdimodset(
    sys: ct.StateSpace | ct.TransferFunction,
    controls: InputSpec | None = None,
    disturbances: InputSpec | None = None,
    faults: InputSpec | None = None,
    faults_sen: InputSpec | None = None,
    noise: InputSpec | None = None,
    aux: InputSpec | None = None,
) -> FDIModel:
    """Build an :class:`FDIModel` from a plant and input/output groups.

    Parameters
    ----------
    sys : control.StateSpace or control.TransferFunction
        Plant ``y = G(s) [inputs]``; a transfer function is converted to a
        minimal realisation.
    controls, disturbances, faults, noise, aux : list of int or str, optional
        0-based input indices (or input names) of the control inputs,
        disturbances, actuator-type faults (the fault enters like that input),
        noise inputs and auxiliary inputs. The same input may be listed as a
        control and as a fault.
    faults_sen : list of int or str, optional
        0-based output indices (or names) that receive an additive sensor
        fault; each adds an identity column to the feedthrough, named
        ``f_<output name>``.

    Returns
    -------
    FDIModel
        Model with inputs ordered ``[u d f w aux]`` (actuator faults first,
        then sensor faults).

    Examples
    --------
    >>> import control as ct
    >>> G = ct.ss([[-1.0]], [[1.0, 1.0]], [[1.0], [2.0]], [[0.0, 0.0], [0.0, 0.0]],
    ...           inputs=["u", "d"], outputs=["y1", "y2"])
    >>> m = fdimodset(G, controls=["u"], disturbances=[1], faults_sen=[1])
    >>> m.sys.input_labels
    ['u', 'd', 'f_y2']
    >>> m.controls, m.disturbances, m.faults
    ([0], [1], [2])
    """
    s = as_ss(sys)
    A, B, C, D = (np.asarray(x, dtype=float) for x in (s.A, s.B, s.C, s.D))
    inl = list(s.input_labels)
    outl = list(s.output_labels)
    iu = _resolve(controls, inl, "control")
    idd = _resolve(disturbances, inl, "disturbance")
    ifa = _resolve(faults, inl, "fault")
    isen = _resolve(faults_sen, outl, "sensor-fault output")
    iw = _resolve(noise, inl, "noise")
    iaux = _resolve(aux, inl, "aux")
    n, p = A.shape[0], C.shape[0]
    groups = [iu, idd, ifa]
    Bs = [B[:, g] for g in groups]
    Ds = [D[:, g] for g in groups]
    names = [inl[i] for i in iu] + [inl[i] for i in idd]
    names += [inl[i] if inl[i] not in names else f"f_{inl[i]}" for i in ifa]
    if isen:
        Bs.append(np.zeros((n, len(isen))))
        Ds.append(np.eye(p)[:, isen])
        names += [f"f_{outl[i]}" for i in isen]
    Bs += [B[:, iw], B[:, iaux]]
    Ds += [D[:, iw], D[:, iaux]]
    names += [inl[i] for i in iw] + [inl[i] for i in iaux]
    # make names unique (an input can be both control and fault)
    seen: dict[str, int] = {}
    uniq: list[str] = []
    for nm in names:
        if nm in seen:
            seen[nm] += 1
            uniq.append(f"{nm}#{seen[nm]}")
        else:
            seen[nm] = 0
            uniq.append(nm)
    Bn = np.hstack(Bs) if Bs else np.zeros((n, 0))
    Dn = np.hstack(Ds) if Ds else np.zeros((p, 0))
    mu, md, mf = len(iu), len(idd), len(ifa) + len(isen)
    mw, ma = len(iw), len(iaux)
    sysn = ct.ss(
        A, Bn.reshape(n, Dn.shape[1]), C.reshape(p, n), Dn, s.dt,
        inputs=uniq, outputs=outl, states=list(s.state_labels),
    )
    off = np.cumsum([0, mu, md, mf, mw])
    return FDIModel(
        sys=sysn,
        controls=list(range(0, mu)),
        disturbances=list(range(off[1], off[1] + md)),
        faults=list(range(off[2], off[2] + mf)),
        noise=list(range(off[3], off[3] + mw)),
        aux=list(range(off[4], off[4] + ma)),
    )
