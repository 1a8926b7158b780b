"""The package's one name per module: an old module name fails, and ``portdock.<old>`` names the new home."""

import subprocess
import sys

import pytest

import portdock


@pytest.mark.parametrize("old, new", [("maps", "portdock.world"), ("planning", "portdock.exact"),
                                      ("dqn", "portdock.learn.dqn"), ("routes", "portdock.route")])
def test_an_old_module_name_says_where_its_names_live(old, new):
    with pytest.raises(AttributeError, match=rf"portdock\.{old} is gone: its names live in {new}\b"):
        getattr(portdock, old)
    with pytest.raises(ImportError):  # no alias module is left behind
        exec(f"import portdock.{old}", {})


def test_an_unknown_name_is_an_ordinary_attribute_error():
    with pytest.raises(AttributeError, match="has no attribute 'nothing_here'"):
        portdock.nothing_here  # noqa: B018


def test_import_portdock_loads_no_torch():
    code = "import sys, portdock, portdock.learn, portdock.world, portdock.exact, portdock.route; print('torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"
