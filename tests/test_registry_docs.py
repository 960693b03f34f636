"""The docs' tables of registered parts are the registries' own (``Registry.table``): a part
added or renamed without its docs fails here, and the message shows the table to paste."""

from pathlib import Path

import pytest

from mfi.control.laws import COMPILED_LAWS
from mfi.controllers import CONTROLLER_BUILDERS
from mfi.kinematics import FAMILIES
from mfi.sensing.estimators import ESTIMATORS
from mfi.sensing.sensor_types import SENSOR_TYPES

DOCS = Path(__file__).resolve().parents[1] / "docs"

TABLES = [
    ("control.md", CONTROLLER_BUILDERS, "controller", False),
    ("control.md", COMPILED_LAWS, "compiled law", True),
    ("kinematics.md", FAMILIES, "family", True),
    ("sensing.md", SENSOR_TYPES, "type", False),
    ("sensing.md", ESTIMATORS, "estimator", False),
]


@pytest.mark.parametrize(("doc", "registry", "header", "code"), TABLES,
                         ids=[f"{d}:{h}" for d, _, h, _ in TABLES])
def test_the_docs_list_exactly_the_registered_parts(doc, registry, header, code):
    table = registry.table(name_header=header, with_code=code)
    text = (DOCS / doc).read_text(encoding="utf-8")
    assert table in text, f"docs/{doc} should hold the table\n{table}"
