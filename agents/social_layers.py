"""ROS ``social_navigation_layers`` (DLu) for the ``social_dwa`` baseline (docs/architecture.md, "Baselines").

Followed from ``social_navigation_layers/src/proxemic_layer.cpp`` and ``passing_layer.cpp`` (the
wg-perception/people repository) and ``cfg/ProxemicLayer.cfg`` for the defaults: ``amplitude`` 77,
``covariance`` 0.25 [m^2], ``cutoff`` 10, ``factor`` 5 [s/m].

* ``gaussian(x, y)``: ``A exp(-(mx^2 / (2 varx) + my^2 / (2 vary)))`` in the frame rotated by ``skew``.
* **Proxemic layer:** round each tracked person at ``c`` with velocity ``v`` (heading ``a = atan2(v)``,
  ``factor = 1 + |v| factor_``): a cell whose bearing from ``c`` is within pi/2 of ``a`` gets the Gaussian
  elongated along ``a`` (``varx = covariance factor``, ``vary = covariance``), the others the round one;
  values below ``cutoff`` are dropped, the value is truncated to an integer.
* **Passing layer:** the same elongated half-Gaussian only, turned to ``atan2(-v) + 1.51`` rad: to the
  person's right as they walk, so that the robot keeps to its own right of oncoming people (the
  package's ``mag`` mixes two frames' components; here ``|v|``).

Both layers are combined into the costmap by maximum (``Costmap.add``) before planning. Vectorized
over cells x people (the package loops over a bounding box of cells per person).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from usan_gym.agents.costmap import Costmap


@dataclass(frozen=True)
class ProxemicParams:
    """``ProxemicLayer.cfg``'s defaults.

    Attributes:
        amplitude: Peak cost.
        covariance: Variance of the round Gaussian [m^2].
        cutoff: Smaller values are not written.
        factor: Elongation per speed [s/m].
    """

    amplitude: float = 77.0
    covariance: float = 0.25
    cutoff: float = 10.0
    factor: float = 5.0


def _half_gaussians(costmap: Costmap, people: np.ndarray, velocities: np.ndarray, params: ProxemicParams,
                    turn: float, sign: float, back: bool) -> np.ndarray:
    """Max over people of the front (elongated) half-Gaussian, and the round back half when ``back``.

    A cell is in front (its bearing within pi/2 of the heading) when ``mx > 0``, ``(mx, my)`` being its
    offset in the person's heading frame; only the cells inside the people's bounding box (grown by
    the package's ``get_radius`` of the most elongated Gaussian) are evaluated.
    """
    out = np.zeros(costmap.costs.shape)
    if len(people) == 0 or params.cutoff >= params.amplitude:
        return out
    heading = np.arctan2(sign * velocities[:, 1], sign * velocities[:, 0]) + turn  # (P,)
    scale = 1.0 + np.linalg.norm(velocities, axis=1) * params.factor
    reach = float(np.sqrt(-2.0 * params.covariance * scale.max() * np.log(params.cutoff / params.amplitude)))
    (c0, r0), (c1, r1) = np.clip(costmap.world_to_cells(np.stack([people.min(axis=0) - reach,
                                                                      people.max(axis=0) + reach]))[0],
                                 0, costmap.params.cells)
    cells = costmap.cell_centres()[r0:r1 + 1, c0:c1 + 1, None, :]  # (h, w, 1, 2)
    if cells.size == 0:
        return out
    rel = cells - people  # (h, w, P, 2)
    cos_h, sin_h = np.cos(heading), np.sin(heading)
    mx = rel[..., 0] * cos_h + rel[..., 1] * sin_h
    my = rel[..., 1] * cos_h - rel[..., 0] * sin_h
    var = params.covariance
    front = np.exp(-(mx**2 / (2 * var * scale) + my**2 / (2 * var)))
    value = params.amplitude * np.where(mx > 0, front, np.exp(-(mx**2 + my**2) / (2 * var)) if back else 0.0)
    value = np.where(value < params.cutoff, 0.0, np.floor(value))
    out[r0:r1 + 1, c0:c1 + 1] = value.max(axis=-1)
    return out


def proxemic_layer(costmap: Costmap, people: np.ndarray, velocities: np.ndarray,
                   params: ProxemicParams | None = None) -> np.ndarray:
    """The proxemic layer's costs (n, n) for people (P, 2) [m] moving at velocities (P, 2) [m/s], robot frame."""
    return _half_gaussians(costmap, people, velocities, params or ProxemicParams(), 0.0, 1.0, back=True)


def passing_layer(costmap: Costmap, people: np.ndarray, velocities: np.ndarray,
                  params: ProxemicParams | None = None) -> np.ndarray:
    """The passing layer's costs (n, n): the elongated half-Gaussian on each person's right."""
    return _half_gaussians(costmap, people, velocities, params or ProxemicParams(), 1.51, -1.0, back=False)


#: The layers ``social_dwa`` adds to the costmap.
SOCIAL_LAYERS = (proxemic_layer, passing_layer)
