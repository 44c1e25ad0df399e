"""The documentation keeps up with the code: every task page's key tables and metric lists match
the registered tasks (scripts/doc_tables.py --check), and the README stays short."""
import re
import subprocess
import sys

from surgisim import ROOT


def test_task_pages_match_the_tables_and_metrics():
    done = subprocess.run([sys.executable, str(ROOT / "scripts" / "doc_tables.py"), "--check"],
                          capture_output=True, text=True, timeout=600)   # guards a hang: 2 s idle
    assert done.returncode == 0, done.stdout + done.stderr


def test_the_readme_is_short_and_its_links_resolve():
    text = (ROOT / "README.md").read_text()
    assert len(text) <= 8000

    for target in re.findall(r"\]\(([^)#]+)", text):
        assert (ROOT / target).exists(), target
