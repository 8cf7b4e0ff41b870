#!/usr/bin/python3
"""Checks an itorl run's report.html (or the DOM a browser made of it, --dump-dom):
  - self-contained: no <script>, no <link>, no src= or href= that leaves the page (SVG's
    xmlns names are not fetched), no <img> from a file;
  - every id in the page once (the inline SVGs' glyphs and clips renamed apart);
  - the final table's numbers equal the run's final.json (success and its standard error to
    3 decimals, return to 2, length to 1, episodes);
  - at least --svgs inline SVG pictures.
usage: check_report.py PAGE RUN [--svgs N]
"""
import argparse
import collections
import json
import os
import sys
from html.parser import HTMLParser


class Page(HTMLParser):
    def __init__(self):
        super().__init__()
        self.ids = collections.Counter()
        self.outside = []
        self.svgs = 0
        self.rows = {}
        self._row = None
        self._cell = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if "id" in a:
            self.ids[a["id"]] += 1
        if tag in ("script", "link", "iframe", "object", "embed"):
            self.outside.append(f"<{tag}>")
        for key in ("src", "href", "xlink:href"):
            v = a.get(key)
            if v is not None and not v.startswith("#") and not v.startswith("data:"):
                self.outside.append(f"{tag} {key}={v}")
        if tag == "img":
            self.outside.append("<img>")
        if tag == "svg":
            self.svgs += 1
        if tag == "tr" and "data-split" in a:
            self._row = a["data-split"]
            self.rows[self._row] = []
        if tag == "td" and self._row:
            self._cell = ""

    def handle_endtag(self, tag):
        if tag == "td" and self._row is not None and self._cell is not None:
            self.rows[self._row].append(self._cell.strip())
            self._cell = None
        if tag == "tr":
            self._row = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell += data


def main():
    p = argparse.ArgumentParser()
    p.add_argument("page")
    p.add_argument("run")
    p.add_argument("--svgs", type=int, default=1)
    args = p.parse_args()
    page = Page()
    page.feed(open(args.page, encoding="utf-8").read())
    problems = []
    if page.outside:
        problems.append(f"reaches outside the page: {page.outside[:5]}")
    twice = [i for i, n in page.ids.items() if n > 1]
    if twice:
        problems.append(f"{len(twice)} ids more than once, e.g. {twice[:3]}")
    if page.svgs < args.svgs:
        problems.append(f"{page.svgs} inline SVGs, expected at least {args.svgs}")
    final = json.load(open(os.path.join(args.run, "final.json")))
    splits = [s for s in ("seen", "new_demo", "new_map") if s in final]
    if sorted(page.rows) != sorted(splits):
        problems.append(f"table rows {sorted(page.rows)}, final.json has {splits}")
    for s in splits:
        r = final[s]
        want = [s, f"{r['success']:.3f}", f"{r['success_se']:.3f}", f"{r['return']:.2f}",
                f"{r['length']:.1f}", str(r["episodes"])]
        if page.rows.get(s) != want:
            problems.append(f"row {s}: {page.rows.get(s)}, final.json {want}")
    if problems:
        sys.exit("check_report.py: " + args.page + ": " + "; ".join(problems))
    print(f"check_report.py: {args.page}: self-contained, {len(page.ids)} ids once each, "
          f"{page.svgs} SVGs, table = final.json ({', '.join(splits)})")


if __name__ == "__main__":
    main()
