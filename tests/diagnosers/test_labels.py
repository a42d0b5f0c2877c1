"""hexfdi.labels: the class set declared once, health strings parsed once."""

import pytest
from hypothesis import given
from hypothesis import strategies as st

from hexfdi import labels
from hexfdi.config import compose


@given(st.integers(min_value=1, max_value=10_000))
def test_health_string_round_trips_through_the_parser(k):
    assert labels.parse_health(labels.health_string(k)) == k
    assert labels.prob_column(k) == f"p_rotor{k}"


@given(st.sampled_from(["healthy", "gust"]), st.one_of(st.none(), st.just(0), st.just("")))
def test_healthy_and_gust_records_are_class_zero(health, rotor):
    assert labels.parse_health(health, rotor) == 0


@given(st.text(max_size=12).filter(lambda s: s not in ("healthy", "gust")
                                   and not (s.startswith("rotor") and s[5:].isdigit()
                                            and s[5:6] not in ("", "0")
                                            and s[5:].isascii())))
def test_any_other_health_string_is_a_one_line_error_naming_it(h):
    with pytest.raises(ValueError) as e:
        labels.parse_health(h, where="scenario 'x'")
    assert repr(h) in str(e.value) and "\n" not in str(e.value)


@pytest.mark.parametrize("bad", ["rotor0", "rotor", "rotor01", "rotor-1", "Rotor1", " rotor1"])
def test_malformed_rotor_strings_are_rejected(bad):
    with pytest.raises(ValueError, match="healthy\\|gust\\|rotor<k>"):
        labels.parse_health(bad)


def test_the_rotor_field_must_agree_with_the_health_string():
    assert labels.parse_health("rotor2", 2) == 2
    assert labels.parse_health("rotor2", float("nan")) == 2
    with pytest.raises(ValueError, match="disagrees"):
        labels.parse_health("rotor2", 6)


def test_paper_class_set_and_derived_names():
    cs = labels.PAPER
    assert cs.classes == (0, 1, 2, 6)
    assert cs.prob_columns == ("p_healthy", "p_rotor1", "p_rotor2", "p_rotor6")
    assert cs.names == ("healthy", "rotor 1", "rotor 2", "rotor 6")
    assert cs.index(6) == 3
    with pytest.raises(ValueError, match="not among"):
        cs.index(3)


def test_every_rotor_is_the_seven_class_set():
    assert labels.every_rotor(6).classes == (0, 1, 2, 3, 4, 5, 6)
    assert labels.named("every_rotor").classes == (0, 1, 2, 3, 4, 5, 6)
    with pytest.raises(ValueError, match="paper\\|every_rotor"):
        labels.named("some")


@pytest.mark.parametrize("rotors", [(), (0, 1), (2, 1), (1, 1)])
def test_a_class_set_needs_distinct_increasing_rotors(rotors):
    with pytest.raises(ValueError, match="rotors"):
        labels.ClassSet(rotors)


def test_the_default_configuration_declares_the_paper_set():
    assert labels.from_config(compose()) == labels.PAPER
    seven = compose(["model.regression.rotors=[1,2,3,4,5,6]"])
    assert labels.from_config(seven).classes == (0, 1, 2, 3, 4, 5, 6)
