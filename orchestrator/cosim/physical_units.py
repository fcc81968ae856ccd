"""Units of measure as FMI and SSP define them: a unit is a factor and an offset on a
product of powers of the SI base units (FMI 2.0/3.0 ``UnitDefinitions/Unit/BaseUnit``,
SSP 1.0 ``ssc:Unit/ssc:BaseUnit``). :class:`UnitDefinition` is the one definition, used by
the SSP reader and writer, the FMU interface (an FMU's own ``UnitDefinitions``) and the
block FMUs we generate.
"""

from __future__ import annotations

from dataclasses import dataclass

#: the SI base units of FMI's and SSP's BaseUnit, in the order their schemas list them
BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


@dataclass(frozen=True)
class UnitDefinition:
    """One ``ssc:Unit`` (or an FMU's ``UnitDefinitions`` entry): a value ``v`` in it is
    ``factor * v + offset`` in the SI base units ``kg^kg m^m s^s A^A K^K mol^mol cd^cd
    rad^rad`` (FMI's and SSP's BaseUnit).

    Attributes
    ----------
    kg, m, s, A, K, mol, cd, rad : int
        The exponent of each base unit.
    factor : float
        [base units / unit].
    offset : float
        [base units].
    """

    kg: int = 0
    m: int = 0
    s: int = 0
    A: int = 0  # noqa: N815 - the SI symbol, as FMI and SSP name the attribute
    K: int = 0  # noqa: N815 - the SI symbol, as FMI and SSP name the attribute
    mol: int = 0
    cd: int = 0
    rad: int = 0
    factor: float = 1.0
    offset: float = 0.0

    @classmethod
    def of(cls, base_unit: object) -> UnitDefinition:
        """The definition of an fmpy ``BaseUnit`` (or anything with its attributes)."""
        exponents = {name: int(getattr(base_unit, name)) for name in BASE_UNITS}
        return cls(
            **exponents,
            factor=float(base_unit.factor),  # type: ignore[attr-defined]
            offset=float(base_unit.offset),  # type: ignore[attr-defined]
        )

    @property
    def exponents(self) -> tuple[int, ...]:
        """The exponents in :data:`BASE_UNITS` order."""
        return tuple(getattr(self, name) for name in BASE_UNITS)

    def attributes(self) -> dict[str, str]:
        """The ``ssc:BaseUnit`` attributes that differ from the schema's defaults."""
        out = {name: str(getattr(self, name)) for name in BASE_UNITS if getattr(self, name)}
        if self.factor != 1.0:
            out["factor"] = repr(self.factor)
        if self.offset != 0.0:
            out["offset"] = repr(self.offset)
        return out

    def __str__(self) -> str:
        """``kg m2 s-3 (factor 1.0, offset 0.0)``: the exponents that are not 0 (``1``: none)."""
        powers = [
            name if power == 1 else f"{name}{power}"
            for name in BASE_UNITS
            if (power := getattr(self, name))
        ]
        return f"{' '.join(powers) or '1'} (factor {self.factor!r}, offset {self.offset!r})"


__all__ = ["BASE_UNITS", "UnitDefinition"]
