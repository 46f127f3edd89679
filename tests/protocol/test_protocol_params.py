"""PROTOCOL.md section 8 is every module's parameters as the code has them: generated, never drifting."""

from __future__ import annotations

from lida.protocol.params import MARKDOWN_BEGIN, MARKDOWN_END, module_params, render_markdown, typed_rows
from tests.support.procs import ROOT


def test_protocol_md_holds_every_parameter_as_the_classes_declare_it():
    text = (ROOT / "PROTOCOL.md").read_text()
    written = text[text.index(MARKDOWN_BEGIN) + len(MARKDOWN_BEGIN) : text.index(MARKDOWN_END)].strip()
    assert written == render_markdown().strip(), (
        "PROTOCOL.md section 8 differs from the parameter classes: run `.venv/bin/lida params --write PROTOCOL.md`"
    )


def test_every_parameter_has_a_type_and_a_meaning_and_floats_are_written_as_floats():
    for name, cls in module_params().items():
        for key, kind, default, meaning in typed_rows(cls):
            assert kind and meaning, f"{name}.{key}: no type or no meaning (a comment after the field)"
            if kind == "float" and default not in ("(required)",):
                assert "." in default or "e" in default or default in ("inf", "nan"), f"{name}.{key} = {default}"
