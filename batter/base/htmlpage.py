"""The page that every report is written into: offline, no external resources."""

from __future__ import annotations

import html
from pathlib import Path

from batter.base.atomic import write_text

PAGE = """<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>{title}</title>
<style>body{{font-family:sans-serif;margin:2em;max-width:1100px}} table{{border-collapse:collapse;font-size:13px}}
td,th{{border:1px solid #bbb;padding:3px 7px;text-align:right}} th{{background:#eee}} img{{max-width:100%}}
td:first-child,th:first-child{{text-align:left}}</style></head>
<body>
<h1>{title}</h1>
{body}
<script>
// Lets a browser check record that every figure loaded: natural sizes end up in the DOM.
window.addEventListener("load", function () {{
  var sizes = Array.prototype.map.call(document.images, function (im) {{
    return im.naturalWidth + "x" + im.naturalHeight; }});
  document.body.setAttribute("data-images", sizes.join(","));
}});
</script>
</body></html>
"""


def write_page(path: Path, title: str, body: str) -> None:
    """Write a report page, whole or not at all (batter.base.atomic)."""
    write_text(path, PAGE.format(title=html.escape(title), body=body))
