import pytest

from nighttrack.errors import UnknownNameError
from nighttrack.registry import Registry


def test_lazy_entry_and_alias():
    reg = Registry("widget")
    reg.add("none", "nighttrack.stage:build_identity", help="identity", aliases=("identity",))
    assert reg.names() == ["none"]
    assert reg.canonical("IDENTITY") == "none"
    stage = reg.build("none")
    assert stage.name == "none"
    assert "identity" in reg and "nope" not in reg


def test_unknown_name_lists_valid_and_suggests():
    reg = Registry("enhancer")
    for name in ("dce", "sct", "darklighter"):
        reg.add(name, lambda: None)
    with pytest.raises(UnknownNameError) as info:
        reg.get("dce++")
    text = str(info.value)
    assert "unknown enhancer 'dce++'" in text and "darklighter, dce, sct" in text and "'dce'" in text
    assert isinstance(info.value, LookupError)


def test_double_registration_is_refused():
    reg = Registry("x")
    reg.add("a", lambda: 1)
    with pytest.raises(ValueError):
        reg.add("a", lambda: 2)
