"""Document rendering: one list of blocks, written as Markdown and as HTML.

One abstraction: a :class:`Document` is an ordered list of blocks (headings, paragraphs, tables,
figures with captions); :meth:`Document.markdown` and :meth:`Document.html` render the same
blocks, so the two files cannot say different things.  Nothing here computes a number.
"""
from __future__ import annotations

import html
import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

__all__ = ["Block", "Document", "fmt"]


@dataclass
class Block:
    kind: str      # "h1", "h2", "p", "table", "image"
    content: object


class Document:
    def __init__(self):
        self.blocks: list[Block] = []

    def h1(self, t): self.blocks.append(Block("h1", t))
    def h2(self, t): self.blocks.append(Block("h2", t))
    def p(self, t): self.blocks.append(Block("p", t))
    def table(self, df: pd.DataFrame): self.blocks.append(Block("table", df))
    def image(self, path, caption): self.blocks.append(Block("image", (path, caption)))

    def markdown(self) -> str:
        out = []
        for b in self.blocks:
            if b.kind == "h1":
                out.append(f"# {b.content}\n")
            elif b.kind == "h2":
                out.append(f"## {b.content}\n")
            elif b.kind == "p":
                out.append(f"{b.content}\n")
            elif b.kind == "table":
                df = b.content
                cols = list(df.columns)
                out.append("| " + " | ".join(map(str, cols)) + " |")
                out.append("| " + " | ".join("---" for _ in cols) + " |")
                for _, row in df.iterrows():
                    out.append("| " + " | ".join(fmt(v) for v in row) + " |")
                out.append("")
            elif b.kind == "image":
                path, cap = b.content
                out.append(f"![{cap}]({path})\n\n*{cap}*\n")
        return "\n".join(out)

    def html(self) -> str:
        out = ["<!doctype html><html><head><meta charset='utf-8'><title>roughgas verification report</title>",
               "<style>body{font-family:sans-serif;max-width:1100px;margin:2em auto;line-height:1.4}"
               "table{border-collapse:collapse;font-size:90%}td,th{border:1px solid #bbb;padding:3px 6px}"
               "img{max-width:100%}figcaption{font-style:italic;margin-bottom:1.5em}</style></head><body>"]
        for b in self.blocks:
            if b.kind in ("h1", "h2"):
                out.append(f"<{b.kind}>{html.escape(b.content)}</{b.kind}>")
            elif b.kind == "p":
                out.append(f"<p>{html.escape(b.content)}</p>")
            elif b.kind == "table":
                df = b.content
                out.append("<table><tr>" + "".join(f"<th>{html.escape(str(c))}</th>" for c in df.columns) + "</tr>")
                for _, row in df.iterrows():
                    out.append("<tr>" + "".join(f"<td>{html.escape(fmt(v))}</td>" for v in row) + "</tr>")
                out.append("</table>")
            elif b.kind == "image":
                path, cap = b.content
                out.append(f"<figure><img src='{html.escape(path)}'><figcaption>{html.escape(cap)}</figcaption></figure>")
        out.append("</body></html>")
        return "\n".join(out)


def fmt(v) -> str:
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "NO"
    if isinstance(v, (float, np.floating)):
        if not math.isfinite(v):
            return str(v)
        return f"{v:.4g}"
    return str(v)
