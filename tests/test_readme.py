"""The README's two commands are the ones CI and users run."""

from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def code_blocks(text):
    blocks, inside, cur = [], False, []
    for line in text.splitlines():
        if line.startswith("```"):
            if inside:
                blocks.append("\n".join(cur).strip())
                cur = []
            inside = not inside
        elif inside:
            cur.append(line)
    return blocks


def test_readme_opens_with_play_then_test_and_ci_runs_the_test_command():
    blocks = code_blocks((ROOT / "README.md").read_text())
    play, test = blocks[0], blocks[1]
    assert "batter-play --level hard" in play and "pip install" in play
    assert "pytest" in test and ".[test]" in test
    ci = [
        ln
        for ln in (ROOT / ".ci" / "run").read_text().splitlines()
        if ln and not ln.startswith("#")
    ]
    assert test in ci
