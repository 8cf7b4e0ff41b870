#!/usr/bin/python3
"""Checks an itorl report.html (or the DOM a browser made of it, --dump-dom). A run's page:
  - self-contained: no <script>, no <link>, no src= or href= that leaves the page (SVG's
    xmlns names are not fetched), no <img> from a file;
  - every id in the page once (the inline SVGs' glyphs and clips renamed apart);
  - the final table's numbers equal the run's final.json (success and its standard error to
    3 decimals, return to 2, length to 1, episodes);
  - at least --svgs inline SVG pictures.
A study's page (--study): self-contained as above, but links to the runs' pages (files that
exist beside it) are allowed; every cell of table.csv is in the results table (data-mean
equal, its text the mean to 2 decimals ± sample std / sqrt(seeds)), with the paper's value
from data/paper/tables.json where it has one; every cell of table_steps.csv, where the study
has one, is in the table at equal env steps (data-table="at_steps") in the same way; every finished
run (runs.csv) is linked.
usage: check_report.py PAGE RUN [--svgs N]
       check_report.py PAGE STUDY_DIR --study [--svgs N] [--paper TABLES.json]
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
        self.links = []
        self.cells = {}  # (task, method, split) -> (data-mean, text)
        self.steps_cells = {}  # the same for the table at equal env steps (data-table=at_steps)
        self._study_cell = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if "id" in a:
            self.ids[a["id"]] += 1
        if tag in ("script", "link", "iframe", "object", "embed"):
            self.outside.append(f"<{tag}>")
        for key in ("src", "href", "xlink:href"):
            v = a.get(key)
            if v is None or v.startswith("#") or v.startswith("data:"):
                continue
            if tag == "a" and key == "href" and "://" not in v and not v.startswith("//"):
                self.links.append(v)  # a page beside this one
            else:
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
        if tag == "td" and "data-task" in a:
            self._study_cell = [(a["data-task"], a["data-method"], a["data-split"]),
                                a["data-mean"], "", a.get("data-table") == "at_steps"]

    def handle_endtag(self, tag):
        if tag == "td" and self._study_cell is not None:
            key, mean, text, at_steps = self._study_cell
            (self.steps_cells if at_steps else self.cells)[key] = (mean, text)
            self._study_cell = None
        if tag == "td" and self._row is not None and self._cell is not None:
            self.rows[self._row].append(self._cell.strip())
            self._cell = None
        if tag == "tr":
            self._row = None

    def handle_data(self, data):
        if self._study_cell is not None:
            self._study_cell[2] += data + " "
        if self._cell is not None:
            self._cell += data


def check_cells(cells, path, paper):
    """The page's cells of one table against the CSV it was written from (mean ± std / √n)."""
    import csv
    problems = []
    rows = list(csv.DictReader(open(path)))
    name = os.path.basename(path)
    for r in rows:
        key = (r["task"], r["method"], r["split"])
        if key not in cells:
            problems.append(f"no cell for {key} of {name}")
            continue
        mean, text = cells[key]
        want = f"{float(r['mean']):.2f}"
        n = int(r["seeds"])
        if n > 1:
            want += f" ± {float(r['std']) / n ** 0.5:.2f}"
        p = paper.get(r["task"], {}).get(r["method"], {}).get(r["split"])
        if p is not None:
            want += f" paper {p['mean']:.2f}"
        if mean != r["mean"] or " ".join(text.split()) != want:
            problems.append(f"{key}: data-mean {mean}, text '{' '.join(text.split())}'; "
                            f"{name} says {r['mean']} and '{want}'")
    if len(cells) != len(rows):
        problems.append(f"{len(cells)} cells, {name} has {len(rows)}")
    return problems


def check_study(page, args):
    import csv
    paper = json.load(open(args.paper))["success"] if args.paper else {}
    problems = check_cells(page.cells, os.path.join(args.run, "table.csv"), paper)
    steps = os.path.join(args.run, "table_steps.csv")
    if os.path.exists(steps):  # the table at equal env steps, without the paper's values
        problems += check_cells(page.steps_cells, steps, {})
    elif page.steps_cells:
        problems.append(f"{len(page.steps_cells)} cells at equal env steps, no table_steps.csv")
    runs = list(csv.DictReader(open(os.path.join(args.run, "runs.csv"))))
    for link in page.links:  # relative to the study's folder, where its report.html is
        if not os.path.exists(os.path.join(args.run, link)):
            problems.append(f"a link to a missing page: {link}")
    if len(page.links) != len(runs):
        problems.append(f"{len(page.links)} run pages linked, runs.csv has {len(runs)} runs")
    return problems


def main():
    p = argparse.ArgumentParser()
    p.add_argument("page")
    p.add_argument("run")
    p.add_argument("--svgs", type=int, default=1)
    p.add_argument("--study", action="store_true")
    p.add_argument("--paper")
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
    if args.study:
        problems += check_study(page, args)
        if problems:
            sys.exit("check_report.py: " + args.page + ": " + "; ".join(problems))
        print(f"check_report.py: {args.page}: self-contained, {len(page.ids)} ids once each, "
              f"{page.svgs} SVGs, {len(page.cells)} cells = table.csv, "
              f"{len(page.steps_cells)} = table_steps.csv, {len(page.links)} run pages")
        return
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
