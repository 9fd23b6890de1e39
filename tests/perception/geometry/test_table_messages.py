"""A message about a parameter names it as the API spells it; the CLI's option is not perception's."""

from __future__ import annotations

import pytest

from perception.errors import OptionError
from perception.geometry.table import parse_table


def test_a_missing_table_names_the_parameter_not_a_flag() -> None:
    with pytest.raises(OptionError) as caught:
        parse_table(None, None)
    err = caught.value
    assert err.parameter == "table"
    assert str(err) == "no table outline: give table="
    assert "--" not in str(err)
    # how a caller that knows its own spelling shows it (the CLI passes its option)
    assert err.render("--table-radius R") == "no table outline: give --table-radius R"


def test_a_bad_radius_names_its_own_parameter() -> None:
    with pytest.raises(OptionError) as caught:
        parse_table(-1.0, None)
    assert caught.value.parameter == "table_radius_m"
    assert str(caught.value).startswith("table_radius_m= must be a positive number of metres")
