"""Write docs/index.md, the site's home page, from README.md (run by ``make docs``): the README's introduction
and its sections up to the layout table, with links rewritten for the site. The README stays the one source."""

from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def home(readme: str) -> str:
    intro = readme[: readme.index("## The physics in a paragraph")]
    body = readme[readme.index("## The physics in a paragraph"): readme.index("## Layout (the data flow)")]
    text = intro + body
    text = text.replace("[`../shared/physics-spec.md`](../shared/physics-spec.md)", "the physics specification")
    text = text.replace("(docs/design_decisions.md)", "(design_decisions.md)")
    return ("<!-- generated from README.md by docs/make_home.py (make docs); edit the README -->\n\n" + text)


if __name__ == "__main__":
    (ROOT / "docs" / "index.md").write_text(home((ROOT / "README.md").read_text()))
