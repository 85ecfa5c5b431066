#!/usr/bin/env python3
"""Rewrites the README's outcome table from pipeline/core/outcome.h (the one list).

tests/pipeline/core/docs_test.cc fails when they differ; run this after adding an
outcome: python3 tools/outcome_table.py
"""
import pathlib
import re

root = pathlib.Path(__file__).resolve().parent.parent
rows = re.findall(r'\{"(\w+)", "([^"]*)"\}', (root / "pipeline/core/outcome.h").read_text())
table = "| outcome | means |\n|---|---|\n" + "".join(f"| `{n}` | {m} |\n" for n, m in rows)
readme = root / "README.md"
text = readme.read_text()
start = text.index("| outcome | means |")
end = text.index("\n\n", start)
readme.write_text(text[:start] + table.rstrip("\n") + text[end:])
