"""``dca fmt``: print canonical form, ``--check`` for CI, ``-i`` to rewrite (keeping comments safe)."""

from __future__ import annotations

from pathlib import Path

import pytest

from dcacli.main import dca_main
from semantics.parse import parse
from semantics.printer import format_spec

MESSY = (
    "process  main ( ) {\n"
    "  internal-event-actions { a ;b }\n"
    '    instantiated-processes{a instof A("h"); b instof A("h");}\n'
    "}\n"
)


def _canonical(text: str) -> str:
    spec, diags = parse(text, "x.dca")
    assert spec is not None, diags
    return format_spec(spec)


def _file(tmp_path: Path, name: str, text: str) -> str:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return str(p)


def test_fmt_prints_the_canonical_form(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _file(tmp_path, "messy.dca", MESSY)
    assert dca_main(["fmt", path]) == 0
    out = capsys.readouterr().out
    assert out == _canonical(MESSY)
    assert "instantiated_processes {" in out
    assert Path(path).read_text(encoding="utf-8") == MESSY  # untouched


def test_fmt_check_names_the_files_that_are_not_canonical(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    messy = _file(tmp_path, "messy.dca", MESSY)
    tidy = _file(tmp_path, "tidy.dca", _canonical(MESSY))
    assert dca_main(["fmt", "--check", tidy]) == 0
    assert capsys.readouterr().out == ""
    assert dca_main(["fmt", "--check", tidy, messy]) == 1
    out = capsys.readouterr().out
    assert f"would reformat {messy}" in out and tidy not in out
    assert "1 file not in canonical form" in out


def test_fmt_in_place_rewrites_and_is_idempotent(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _file(tmp_path, "messy.dca", MESSY)
    assert dca_main(["fmt", "-i", path]) == 0
    assert f"reformatted {path}" in capsys.readouterr().out
    first = Path(path).read_text(encoding="utf-8")
    assert first == _canonical(MESSY)
    assert dca_main(["fmt", "--in-place", path]) == 0
    assert capsys.readouterr().out == ""
    assert Path(path).read_text(encoding="utf-8") == first


def test_fmt_in_place_keeps_comments(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    text = "// the title\n" + MESSY.replace("{ a ;b }", "{ a ;b // then b\n }")
    path = _file(tmp_path, "commented.dca", text)
    assert dca_main(["fmt", "-i", path]) == 0
    assert f"reformatted {path}" in capsys.readouterr().out
    out = Path(path).read_text(encoding="utf-8")
    assert out.startswith("// the title\nprocess main() {\n")
    assert "        a ; b // then b\n" in out
    assert dca_main(["fmt", "--check", path]) == 0
    assert dca_main(["fmt", path]) == 0
    assert capsys.readouterr().out == out  # printing keeps them too


#: The paper's listing as printed keeps the paper's typography (hyphenated keywords, its
#: layout): it is a document of what was published, not a spec to tidy.
_AS_PRINTED = "door_opening_as_printed.dca"


def test_every_example_is_in_canonical_form(capsys: pytest.CaptureFixture[str]) -> None:
    examples = Path(__file__).resolve().parents[2] / "examples"
    specs = [p for p in sorted(examples.rglob("*.dca")) if p.name != _AS_PRINTED]
    assert len(specs) >= 7
    assert dca_main(["fmt", "--check", *map(str, specs)]) == 0, capsys.readouterr().out


def test_fmt_reports_syntax_errors_and_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = _file(tmp_path, "bad.dca", "process main( {\n")
    good = _file(tmp_path, "good.dca", MESSY)
    assert dca_main(["fmt", bad, good]) == 2
    captured = capsys.readouterr()
    assert "error[E01" in captured.err and f"{bad}:1:" in captured.err
    assert captured.out == _canonical(MESSY)  # the good file is still printed
    assert dca_main(["fmt", str(tmp_path / "missing.dca")]) == 2
    assert "error[E0001]" in capsys.readouterr().err


def test_fmt_check_and_in_place_are_exclusive(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as e:
        dca_main(["fmt", "--check", "-i", _file(tmp_path, "x.dca", MESSY)])
    assert e.value.code == 2
    capsys.readouterr()
