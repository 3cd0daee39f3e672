"""docs/api.md is what scripts/api_docs.py writes from the code (issue 29 item 7): a public
name, signature or docstring that changed without the page being regenerated fails here."""

from .scripts import load_script


def test_api_page_is_current():
    api_docs = load_script("api_docs")
    problem = api_docs.check()
    assert problem is None, problem


def test_api_page_has_no_machine_specifics():
    """No memory address or path of this checkout in the page (it must be the same anywhere)."""
    api_docs = load_script("api_docs")
    text = api_docs.render()
    assert " at 0x" not in text
    assert str(api_docs.ROOT) not in text


def test_check_names_the_command(tmp_path, monkeypatch):
    """A stale or missing page is reported with the command that regenerates it."""
    api_docs = load_script("api_docs")
    stale = tmp_path / "api.md"
    stale.write_text("# API reference\n")
    monkeypatch.setattr(api_docs, "OUTPUT", stale)
    assert "stale" in api_docs.check() and api_docs.COMMAND in api_docs.check()
    assert api_docs.main(["--check"]) == 1
    stale.unlink()
    assert "missing" in api_docs.check()
    assert api_docs.main([]) == 0 and api_docs.check() is None
