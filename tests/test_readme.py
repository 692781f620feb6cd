"""The README's worked example runs as written."""
import os
import re

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_readme_python_example_runs():
    text = open(os.path.join(ROOT, "README.md")).read()
    code = re.search(r"```python\n(.*?)```", text, re.S).group(1)
    exec(compile(code, "README.md", "exec"), {})


def test_readme_names_the_two_setup_commands():
    text = open(os.path.join(ROOT, "README.md")).read()
    assert "pip install -e .[test] && python -m harness report" in text
    assert "pip install -e .[test] && python -m pytest -q" in text
    ci = open(os.path.join(ROOT, ".ci", "run")).read()
    assert "python -m pytest -q" in ci and "pip install" in ci
