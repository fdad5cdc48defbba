"""One design's computed cycle as the API hands it out: plain floats, its document, the full result.

``api.run_cycle`` and the optimiser (its optimum's cycle) return it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .design import Design


@dataclass(frozen=True)
class CycleRun:
    """One design's cycle: plain floats, the document of ``deg cycle run --json``, and the full result.

    result: the core's :class:`~degcli.core.cycles.CycleResult` (a batch of one).
    """

    design: Design
    result: object

    @property
    def harvested_J(self) -> float:
        """Harvested energy per cycle [J]."""
        return float(self.result.harvested_J[0])

    @property
    def harvested_J_per_m3(self) -> float:
        return float(self.result.harvested_J_per_m3[0])

    @property
    def balance_residual(self) -> float:
        return float(self.result.balance_residual[0])

    @property
    def power_W(self) -> float:
        """Average power at the cycle's frequency [W] (nan when it has none: infinitely slow)."""
        return float(self.result.power_W[0])

    @property
    def efficiency(self) -> float:
        """Net electrical energy out / net mechanical work in per cycle [-]."""
        return float(self.result.efficiency[0])

    @property
    def dissipated_J(self) -> dict[str, float]:
        """Energy dissipated per cycle [J]: viscous (branches) and leakage."""
        return {"viscous": float(self.result.dissipated_viscous_J[0]),
                "leakage": float(self.result.dissipated_leakage_J[0])}

    @property
    def first_cycle(self) -> "CycleRun":
        """The first cycle from a relaxed, uncharged film (for an elastic film, the cycle itself)."""
        first = getattr(self.result, "first_cycle", None)
        return self if first is None else CycleRun(self.design, first)

    @property
    def energies_J(self) -> dict[str, float]:
        """The shape's energies [J] by key (as in ``energy_J`` of the JSON document)."""
        return {k: float(np.ravel(v)[0]) for k, (_, v) in self.result.energy_items().items()}

    @property
    def states(self) -> dict[str, dict[str, float]]:
        """Each state's stretch, charge, voltage, stress and fields (SI)."""
        from .present.report import state_rows

        return state_rows(self.result)

    @property
    def peak(self) -> dict:
        """The cycle's highest voltage [V] and true field [V/m], each with its leg and stretch (as ``peak``
        of the JSON document)."""
        from .present.report import peak_rows

        return peak_rows(self.result)

    @property
    def within_limits(self) -> bool:
        from .core.verdict import verdict

        return bool(verdict(self.result).within_limits[0])

    def to_dict(self, figures: list[str] | None = None) -> dict:
        """The JSON document of ``deg cycle run --json`` (figures: the paths it lists)."""
        from .present.report import cycle_document

        return cycle_document(self.result, self.design.name, self.design.material_name, figures,
                              warnings=self.design.warnings())
