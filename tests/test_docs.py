"""The documentation's generated pages are what their sources give (``python docs/generate.py``)."""

from script_loader import load_script


def _generate():
    return load_script("docs/generate.py")


def test_generated_pages_are_current():
    gen = _generate()
    for name, make in gen.PAGES.items():
        path = gen.OUT / name
        assert path.is_file() and path.read_text(encoding="utf-8") == make(), (
            f"docs/generated/{name} is out of date: run python docs/generate.py"
        )


def test_configuration_page_documents_every_setting():
    import dataclasses

    from fault_aircraft_env.task import TaskConfig

    page = _generate().configuration()
    fields = [f.name for f in dataclasses.fields(TaskConfig) if f.init and not f.name.startswith("_")]
    for name in fields:
        assert f"| `{name}` |" in page
    assert "(undocumented)" not in page  # every field has its text in TaskConfig's docstring
