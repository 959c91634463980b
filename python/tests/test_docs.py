"""docs/python.md and the README held to the package: the README's example runs as written,
and the API page names every function, member and argument the package has."""

import inspect
import re

import laservs


def python_blocks(text):
    return re.findall(r"```python\n(.*?)```", text, re.S)


def test_the_readme_example_runs_and_is_the_docs(root, tmp_path, monkeypatch, capsys):
    readme = (root / "README.md").read_text()
    docs = (root / "docs" / "python.md").read_text()
    (example,) = python_blocks(readme)
    assert example in python_blocks(docs)
    assert len(example.strip().splitlines()) == 5
    (tmp_path / "configs").symlink_to(root / "configs")
    monkeypatch.chdir(tmp_path)
    exec(compile(example, "README.md", "exec"), {})
    out = capsys.readouterr().out
    assert "standard" in out and "converged" in out
    assert (tmp_path / "runs" / "robustness" / "summary.json").exists()


def test_the_api_page_names_every_function_and_argument(root):
    docs = (root / "docs" / "python.md").read_text()
    for name in laservs.__all__:
        thing = getattr(laservs, name)
        if inspect.isfunction(thing):
            heading = re.search(rf"^### `laservs\.{name}\((.*?)\)", docs, re.M)
            assert heading, f"docs/python.md has no heading for laservs.{name}"
            for p in inspect.signature(thing).parameters:
                assert re.search(rf"\b{p}\b", heading.group(1)), f"{name}: `{p}` undocumented"
    for p in inspect.signature(laservs.run).parameters:
        assert f"| `{p}` |" in docs, f"run's `{p}` is not in the argument table"
    for member in ["dir", "summary", "trials", "verdict"]:
        assert hasattr(laservs.Report, member) or member == "dir"
        assert re.search(rf"^\| `{member}", docs, re.M), f"Report.{member} undocumented"
    for attribute in ["key", "line", "file", "reason"]:
        assert f"| `{attribute}` |" in docs
        assert attribute in inspect.signature(laservs.ConfigError.__init__).parameters
