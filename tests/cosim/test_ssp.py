"""The SSP reader's parameter values and experiment, and the writer that produces them.

A system written by :func:`orchestrator.cosim.ssp_writer.ssd_text` reads back with every
bound value bit for bit (reals as the shortest text that reads back to the same double),
values from an ``.ssv`` file as from inline ``ParameterValues``, and a scenario on the
system takes them as its units' parameters, its own values winning; the system's
DefaultExperiment gives the run's times the scenario does not. What the reader cannot
honour is an error naming the file and the element, never ignored.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from orchestrator.cosim.scenario import parse_scenario
from orchestrator.cosim.ssp import Connection, read_ssd
from orchestrator.cosim.ssp_writer import Component, Connector, SystemSpec, ssd_text
from orchestrator.errors import ScenarioError

VALUES = {
    "gain": -0.057787534499221874,  # 17 significant digits
    "tiny": 1e-300,
    "seed": 1486016564,
    "on": True,
    "off": False,
    "label": 'a "quoted" <name> & more',
}


def write_system(folder: Path, values: dict[str, object], stop: float | None = 36.35) -> Path:
    """A two-component system (the FMU files need not exist to be read)."""
    spec = SystemSpec(
        "two",
        [
            Component(
                "a",
                folder / "fmus" / "A.fmu",
                [Connector("y", "output")],
                dict(values),
            ),
            Component("b", folder / "fmus" / "B.fmu", [Connector("u", "input")]),
        ],
        [Connection("a", "y", "b", "u")],
        start_time=0.0,
        stop_time=stop,
        description="a -- b",
    )
    path = folder / "SystemStructure.ssd"
    path.write_text(ssd_text(spec, folder), encoding="utf-8")
    return path


def test_written_values_read_back_bit_for_bit(tmp_path: Path) -> None:
    system = read_ssd(write_system(tmp_path, VALUES))
    assert system.components == {
        "a": (tmp_path / "fmus" / "A.fmu").resolve(),
        "b": (tmp_path / "fmus" / "B.fmu").resolve(),
    }
    assert system.connections == [Connection("a", "y", "b", "u")]
    assert system.parameters == {"a": VALUES}  # b binds nothing
    for name, value in VALUES.items():
        assert type(system.parameters["a"][name]) is type(value), name
    assert (system.start_time, system.stop_time) == (0.0, 36.35)
    text = (tmp_path / "SystemStructure.ssd").read_text()
    assert 'source="fmus/A.fmu"' in text  # relative to the file's folder
    assert "a - - b" in text  # "--" may not appear in an XML comment


def test_values_from_an_ssv_file_and_later_bindings_win(tmp_path: Path) -> None:
    path = write_system(tmp_path, {"gain": 1.0, "seed": 3})
    (tmp_path / "more.ssv").write_text(
        '<ssv:ParameterSet version="1.0" name="more" '
        'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues">'
        '<ssv:Parameters><ssv:Parameter name="gain"><ssv:Real value="2.5"/></ssv:Parameter>'
        "</ssv:Parameters></ssv:ParameterSet>"
    )
    text = path.read_text().replace(
        "          </ssd:ParameterBinding>\n",
        '          </ssd:ParameterBinding>\n          <ssd:ParameterBinding source="more.ssv"/>\n',
    )
    path.write_text(text)
    assert read_ssd(path).parameters["a"] == {"gain": 2.5, "seed": 3}
    # a description read again is the caller's own, and an edited .ssv is read afresh
    read_ssd(path).parameters["a"]["gain"] = -1.0
    assert read_ssd(path).parameters["a"]["gain"] == 2.5
    ssv = tmp_path / "more.ssv"
    ssv.write_text(ssv.read_text().replace('value="2.5"', 'value="4.25"'))
    assert read_ssd(path).parameters["a"] == {"gain": 4.25, "seed": 3}


def test_scenario_takes_the_system_values_under_its_own(tmp_path: Path) -> None:
    path = write_system(tmp_path, {"gain": 1.0, "seed": 3})
    scenario = parse_scenario(
        {
            "system": str(path),
            "units": {"a": {"parameters": {"seed": 7}}},
            "run": {"step": 0.05},
        }
    )
    assert scenario.units["a"].parameters == {"gain": 1.0, "seed": 7}
    assert scenario.run.stop_time == 36.35  # the DefaultExperiment's
    given = parse_scenario({"system": str(path), "run": {"stop_time": 2.0}})
    assert given.run.stop_time == 2.0
    assert given.units["a"].parameters == {"gain": 1.0, "seed": 3}
    without = parse_scenario({"system": str(write_system(tmp_path, {}, stop=None))})
    assert without.run.stop_time == 20.0  # RunSettings' default
    assert "a" not in without.units


@pytest.mark.parametrize(
    ("edit", "problem"),
    [
        (
            ("</ssd:ParameterValues>", "</ssd:ParameterValues><ssd:ParameterMapping/>"),
            "ParameterMapping: needs 'source' or an ssm:ParameterMapping",
        ),
        (
            ("<ssd:ParameterBinding>", '<ssd:ParameterBinding type="text/csv">'),
            "type 'text/csv'",
        ),
        (('<ssv:Real value="1.0"/>', '<ssv:Real value="fast"/>'), "not a finite number"),
        (('<ssv:Real value="1.0"/>', '<ssv:Real value="nan"/>'), "not a finite number"),
        (('<ssv:Real value="1.0"/>', '<ssv:Complex value="1"/>'), "ssv:Complex values are not"),
        (('<ssv:Real value="1.0"/>', '<ssv:Binary value="xyz"/>'), "not hexadecimal"),
        (('<ssv:Integer value="3"/>', '<ssv:Integer value="3.5"/>'), "not an integer"),
        (("<ssd:ParameterBinding>", '<ssd:ParameterBinding source="none.ssv">'), "both"),
        (('stopTime="36.35"', 'stopTime="soon"'), "DefaultExperiment stopTime"),
    ],
)
def test_what_the_reader_cannot_honour_is_an_error(
    tmp_path: Path, edit: tuple[str, str], problem: str
) -> None:
    path = write_system(tmp_path, {"gain": 1.0, "seed": 3})
    text = path.read_text()
    assert edit[0] in text
    path.write_text(text.replace(edit[0], edit[1], 1))
    with pytest.raises(ScenarioError, match=problem) as info:
        read_ssd(path)
    assert str(path) in str(info.value)


def test_a_missing_ssv_file_is_named(tmp_path: Path) -> None:
    path = write_system(tmp_path, {})
    text = path.read_text().replace(
        '        </ssd:Connectors>\n      </ssd:Component>\n      <ssd:Component name="b"',
        "        </ssd:Connectors>\n        <ssd:ParameterBindings>"
        '<ssd:ParameterBinding source="gone.ssv"/></ssd:ParameterBindings>\n'
        '      </ssd:Component>\n      <ssd:Component name="b"',
    )
    path.write_text(text)
    with pytest.raises(ScenarioError, match="no such parameter file.*gone.ssv"):
        read_ssd(path)


def test_unbindable_values_are_refused_by_the_writer(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="cannot be bound"):
        write_system(tmp_path, {"x": math.inf})
    with pytest.raises(TypeError, match="cannot be bound"):
        write_system(tmp_path, {"x": [1.0]})
