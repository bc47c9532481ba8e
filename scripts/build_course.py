"""Build the course as a static site: every notebook executed, the docs and the study report, offline.

    .venv/bin/python scripts/build_course.py              # real defaults (make course; up to ~45 min on 2 cores)
    .venv/bin/python scripts/build_course.py --small      # the notebook tests' small sizes (make course SMALL=1)

The site lands in ``build/course/`` (``--out``), mirroring the repository's layout so that relative links
between pages keep working: ``index.html``, ``notebooks/NN_*.html``, ``notebooks/solutions/*.html``,
``docs/*.html`` (with the images they show), ``results/study/report.html`` (with its figures). Open
``build/course/index.html`` in a browser (``file://``) or serve the folder (``python -m http.server``).

How it is made:

* **Execution.** Each notebook (and its worked solutions) runs with nbclient in a fresh Python process, from a
  copy in a scratch folder (nothing is written into the repository; the system's temporary folder points into
  the scratch too), with ``MPLBACKEND=Agg``, off-screen VTK, ``HEARTKIT_STATIC=1`` and
  ``PYVISTA_JUPYTER_BACKEND=static`` (3D views are PNGs, not trame widgets, which need a live kernel) and the
  network blocked (``tests/netguard``). ``--small`` injects, after each notebook's cell tagged ``parameters``,
  the small values its test module (``tests/test_notebook_NN.py``) uses, and sets ``HEARTKIT_FAST=1``.
  A cell that fails, or writes to stderr, fails the build: every notebook still runs, then the build exits 1
  naming each notebook, cell and error.
* **Rendering.** nbconvert's ``lab`` HTML template, with its CDN scripts (require.js, MathJax, mermaid, the
  widget manager) taken out; markdown files through Python-Markdown. Math (``$...$``, ``$$...$$``) is turned
  into MathML at build time (latex2mathml), which browsers draw natively: the site loads no script, font or
  stylesheet from anywhere. An ipywidgets panel (a slider over a picture) becomes its picture at the
  controls' first values, with a line saying what the controls are. Links to ``.md`` and ``.ipynb`` files that
  are part of the site point at their pages; images that markdown shows are copied beside their pages.
"""

from __future__ import annotations

import argparse
import html
import importlib
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TESTS = ROOT / "tests"
NOTEBOOKS = ROOT / "notebooks"

#: per notebook number: what ``--small`` injects into the notebook and into its solutions, beyond the ``SMALL`` of
#: ``tests/test_notebook_NN.py`` (the notebook gets ``SMALL`` itself). ``"SMALL"`` stands for that dict; a
#: callable gets the scratch folder (for the output folders the tests point into a temporary folder).
#: Mirrors what each test module passes to ``run_checked``.
SOLUTIONS_SMALL = {
    "01": "SMALL", "02": "SMALL", "03": "SMALL", "04": "SMALL",
    "05": {"COUNTS": (25, 100), "SIZE": 32, "THREADS": 1},
    "06": None,
    "07": {"THREADS": 1},
    "08": "SMALL+OUT",
}
EXTRA = {"04": lambda work: {"RESULTS": str(work / "nb04_results")},
         "08": lambda work: {"OUT": str(work / "nb08_out")}}


def small_parameters(number: str, solutions: bool, work: Path) -> dict | None:
    """What ``--small`` injects into notebook ``number`` (or its solutions) run in scratch folder ``work``."""
    if not (TESTS / f"test_notebook_{number}.py").exists():  # a notebook without tests yet: its own defaults
        print(f"build_course: note: no tests/test_notebook_{number}.py, so no small sizes for notebook {number}")
        return None
    sys.path.insert(0, str(TESTS))
    try:
        small = dict(getattr(importlib.import_module(f"test_notebook_{number}"), "SMALL", {}))
    finally:
        sys.path.remove(str(TESTS))
    extra = EXTRA.get(number, lambda w: {})(work)
    if not solutions:
        return {**small, **extra}
    spec = SOLUTIONS_SMALL.get(number, "SMALL")
    if spec is None:
        return None
    if spec == "SMALL":
        return small
    if spec == "SMALL+OUT":
        return {**small, **extra}
    return dict(spec)


# --------------------------------------------------------------------------- execution
@dataclass
class Run:
    """One executed notebook: where it came from, the executed copy, how long it took, what went wrong."""

    source: Path  # notebooks/<rel>
    rel: str  # path under notebooks/
    executed: Path | None = None
    seconds: float = 0.0
    failures: list = field(default_factory=list)


def execute(rel: str, scratch: Path, small: bool, timeout: int, env: dict) -> Run:
    """Run ``notebooks/<rel>`` from a copy in ``scratch`` (parameters injected with ``--small``)."""
    import nbformat

    sys.path.insert(0, str(TESTS))
    try:
        from nbrun import RUNNER, guarded_env, inject_parameters, network_attempts, problems
    finally:
        sys.path.remove(str(TESTS))
    run = Run(source=NOTEBOOKS / rel, rel=rel)
    number = Path(rel).name[:2]
    work = scratch / "run" / Path(rel).parent
    work.mkdir(parents=True, exist_ok=True)
    nb = nbformat.read(run.source, as_version=4)
    injected = None
    params = small_parameters(number, "solutions" in Path(rel).parts, scratch) if small else None
    if params:
        try:
            nb = inject_parameters(nb, params)
        except ValueError as e:
            run.failures.append(f"--small: {e}")
            return run
        injected = next(i for i, c in enumerate(nb.cells) if "injected-parameters" in c.metadata.get("tags", []))
    src = work / ("in_" + run.source.name)
    dst = work / run.source.name
    nbformat.write(nb, src)
    netlog = scratch / f"network_{number}.log"
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", RUNNER, str(src), str(dst), str(timeout), str(work)],
                          env=guarded_env(env, netlog), capture_output=True, text=True, cwd=work)
    run.seconds = time.perf_counter() - t0
    if not dst.exists():
        run.failures.append(f"the runner wrote no notebook (exit {proc.returncode}):\n{proc.stderr[-4000:]}")
        return run
    run.executed = dst
    executed = nbformat.read(dst, as_version=4)
    run.failures += problems(executed, injected)
    if proc.returncode != 0 and not run.failures:
        run.failures.append(f"the runner failed (exit {proc.returncode}):\n{proc.stderr[-4000:]}")
    run.failures += [f"tried the network: {line}" for line in network_attempts(netlog)]
    return run


def course_notebooks(solutions: bool, only: set | None) -> list:
    """``notebooks/NN_*.ipynb`` (and ``notebooks/solutions/NN_*``), in course order, as paths under notebooks/."""
    out = []
    for p in sorted(NOTEBOOKS.glob("[0-9][0-9]_*.ipynb")):
        if only and p.name[:2] not in only:
            continue
        out.append(p.name)
        sol = sorted((NOTEBOOKS / "solutions").glob(p.name[:2] + "_*.ipynb"))
        if solutions:
            out += [f"solutions/{s.name}" for s in sol]
    return out


# --------------------------------------------------------------------------- math
_FENCE = re.compile(r"^(```|~~~).*?^\1[ \t]*$", re.S | re.M)
_CODE = re.compile(r"(`+)(?!`).+?(?<!`)\1(?!`)", re.S)
_MATH = re.compile(r"\$\$(.+?)\$\$|(?<![\\$])\$(?![\s$])((?:\\\$|[^$\n])+?)(?<![\s\\])\$(?!\d)", re.S)
#: TeX that latex2mathml does not read, rewritten to what it does (the same symbols)
_TEX_FIXES = [(re.compile(r"\\arg(?![a-zA-Z])"), r"\\operatorname{arg}"),
              (re.compile(r"\\(big|Big|bigg|Bigg)([lr]?)\\[lr]?Vert(?![a-zA-Z])"), "\\\\\\1\\2‖"),
              (re.compile(r"\\(big|Big|bigg|Bigg)([lr]?)\\\|"), "\\\\\\1\\2‖"),
              (re.compile(r"\\(big|Big|bigg|Bigg)([lr]?)\\[lr]vert(?![a-zA-Z])"), "\\\\\\1\\2|")]


class Math:
    """Math taken out of markdown before it is rendered (placeholders) and put back as MathML after."""

    def __init__(self):
        self.found: dict[str, str] = {}
        self.unread: list[str] = []  # TeX commands latex2mathml left as text (shown raw on the page)

    def protect(self, text: str) -> str:
        """``text`` with every ``$...$`` / ``$$...$$`` outside code replaced by a placeholder."""
        keep: list[str] = []

        def hide(m):
            keep.append(m.group(0))
            return f"\x00{len(keep) - 1}\x00"

        text = _CODE.sub(hide, _FENCE.sub(hide, text))
        text = _MATH.sub(self._placeholder, text)
        return re.sub(r"\x00(\d+)\x00", lambda m: keep[int(m.group(1))], text)

    def _placeholder(self, m) -> str:
        from latex2mathml.converter import convert

        block = m.group(1) is not None
        tex = (m.group(1) if block else m.group(2)).strip()
        for pat, rep in _TEX_FIXES:
            tex = pat.sub(rep, tex)
        try:
            mathml = convert(tex, display="block" if block else "inline")
        except Exception as e:  # noqa: BLE001 - reported, the TeX stays visible
            self.unread.append(f"{tex[:80]!r}: {type(e).__name__}: {e}")
            mathml = f'<code class="tex">{html.escape(m.group(0))}</code>'
        for cmd in re.findall(r">(\\[a-zA-Z]+)<", mathml):
            self.unread.append(f"{cmd} in {tex[:80]!r}")
        key = f"MATHPLACEHOLDER{len(self.found):05d}X"
        self.found[key] = mathml
        return key

    def restore(self, text: str) -> str:
        return re.sub(r"MATHPLACEHOLDER\d{5}X", lambda m: self.found.get(m.group(0), m.group(0)), text)


# --------------------------------------------------------------------------- widgets
def _widget_tree(state: dict, model_id: str, seen=None) -> list:
    """Every widget model reachable from ``model_id`` (children, box contents), depth first."""
    seen = seen if seen is not None else set()
    if model_id in seen or model_id not in state:
        return []
    seen.add(model_id)
    out = [state[model_id]]
    for v in state[model_id].get("state", {}).values():
        for ref in v if isinstance(v, list) else [v]:
            if isinstance(ref, str) and ref.startswith("IPY_MODEL_"):
                out += _widget_tree(state, ref[len("IPY_MODEL_"):], seen)
    return out


def freeze_widgets(nb) -> int:
    """Replace every widget output by its picture(s) at the controls' first values and a line naming the
    controls; drop the widget state (a static page has no kernel to move them). Returns how many were frozen."""
    import nbformat

    state = nb.metadata.get("widgets", {}).get("application/vnd.jupyter.widget-state+json", {}).get("state", {})
    frozen = 0
    for c in nb.cells:
        if c.cell_type != "code":
            continue
        outs = []
        for o in c.get("outputs", []):
            view = o.get("data", {}).get("application/vnd.jupyter.widget-view+json")
            if not view:
                outs.append(o)
                continue
            frozen += 1
            models = _widget_tree(state, view.get("model_id", ""))
            controls, pictures = [], []
            for m in models:
                s = m.get("state", {})
                if m.get("model_name") == "ImageModel":
                    buf = [b for b in m.get("buffers", []) if b.get("path") == ["value"]]
                    if buf:
                        pictures.append((s.get("format", "png"), buf[0]["data"]))
                elif ("value" in s or "index" in s) and s.get("description") is not None and m.get("model_name", "").endswith(
                        ("SliderModel", "DropdownModel", "CheckboxModel", "ToggleButtonsModel", "TextModel",
                         "RadioButtonsModel", "SelectModel")):
                    value = s.get("value")
                    if "DropdownModel" in m["model_name"] or "SelectModel" in m["model_name"] \
                            or "RadioButtons" in m["model_name"] or "ToggleButtons" in m["model_name"]:
                        labels = s.get("_options_labels", [])
                        idx = s.get("index")
                        value = labels[idx] if isinstance(idx, int) and idx < len(labels) else value
                    controls.append(f"{s.get('description') or 'control'} = {value}")
            note = ("Interactive in JupyterLab" + (f" ({', '.join(html.escape(str(x)) for x in controls)})"
                                                  if controls else "") + ": shown here at its first values.")
            outs.append(nbformat.v4.new_output("display_data", data={
                "text/html": f'<p class="course-widget-note">{note}</p>'}))
            for fmt, data in pictures:
                outs.append(nbformat.v4.new_output("display_data", data={f"image/{fmt}": data,
                                                                          "text/plain": "<the widget's picture>"}))
            if not pictures:
                text = o.get("data", {}).get("text/plain")
                if text:
                    outs.append(nbformat.v4.new_output("display_data", data={"text/plain": text}))
        c.outputs = outs
    nb.metadata.pop("widgets", None)
    return frozen


# --------------------------------------------------------------------------- pages
CSS = """
body.course { margin: 0; font-family: system-ui, -apple-system, "Segoe UI", Roboto, sans-serif; line-height: 1.55;
  color: #1f2328; }
.course-nav { position: sticky; top: 0; z-index: 10; background: #f6f8fa; border-bottom: 1px solid #d0d7de;
  padding: 0.45em 1.2em; font-size: 0.95em; display: flex; gap: 1.4em; flex-wrap: wrap; }
.course-nav a { color: #0969da; text-decoration: none; }
.course-nav .here { color: #57606a; }
main.course-md { max-width: 58em; margin: 1.5em auto 4em; padding: 0 1.2em; }
main.course-md img { max-width: 100%; }
main.course-md table { border-collapse: collapse; margin: 1em 0; }
main.course-md th, main.course-md td { border: 1px solid #d0d7de; padding: 0.25em 0.6em; }
main.course-md pre { background: #f6f8fa; padding: 0.8em; overflow-x: auto; }
main.course-md code { background: #f6f8fa; padding: 0.05em 0.3em; font-size: 0.92em; }
main.course-md pre code { background: none; padding: 0; }
math[display="block"] { display: block; margin: 0.7em 0; overflow-x: auto; }
.course-widget-note { font-style: italic; color: #57606a; margin: 0.2em 0; }
ul.course-list li { margin: 0.3em 0; }
.course-small { color: #57606a; font-size: 0.9em; }
"""

_NB_TEMPLATE = """{%- extends 'index.html.j2' -%}
{%- block html_head_js -%}{%- endblock html_head_js -%}
{%- block jupyter_widgets -%}{%- endblock jupyter_widgets -%}
{%- block html_head_js_mathjax -%}{%- endblock html_head_js_mathjax -%}
{%- block html_head_js_mermaidjs -%}{%- endblock html_head_js_mermaidjs -%}
"""


def _title(markdown_text: str, fallback: str) -> str:
    m = re.search(r"^#\s+(.+)$", markdown_text, flags=re.M)
    return re.sub(r"[`*_]", "", m.group(1)).strip() if m else fallback


def _slug(text: str) -> str:
    """A GitHub-style heading anchor (lowercase, punctuation dropped, spaces to hyphens)."""
    text = re.sub(r"<[^>]+>", "", text).strip().lower()
    text = re.sub(r"[^\w\- ]", "", text, flags=re.U)
    return text.replace(" ", "-")


def _nav(page: Path, out: Path, prev_next=None) -> str:
    up = os.path.relpath(out / "index.html", page.parent)
    parts = [f'<a href="{up}">heartkit course</a>']
    if prev_next:
        for label, target, title in prev_next:
            if target is not None:
                parts.append(f'<a href="{os.path.relpath(target, page.parent)}" title="{html.escape(title)}">'
                             f"{label}</a>")
    css = os.path.relpath(out / "_static" / "course.css", page.parent)
    return f'<link rel="stylesheet" href="{css}">', f'<nav class="course-nav">{" ".join(parts)}</nav>'


def _insert_nav(doc: str, head: str, nav: str) -> str:
    doc = doc.replace("</head>", head + "\n</head>", 1)
    return re.sub(r"(<body[^>]*>)", lambda m: m.group(1).replace("<body", '<body data-course="1"') + nav, doc,
                  count=1)


def render_notebook(executed: Path, rel: str, out: Path, math: Math, prev_next) -> tuple[Path, str]:
    """Write ``out/notebooks/<rel>.html`` from an executed notebook; returns ``(page, title)``."""
    import nbformat
    from nbconvert import HTMLExporter

    nb = nbformat.read(executed, as_version=4)
    # a notebook the tests executed (make course-ci's --reuse) carries their value-capture cell: not course text
    nb.cells = [c for c in nb.cells if "test-capture" not in c.get("metadata", {}).get("tags", [])]
    freeze_widgets(nb)
    for c in nb.cells:
        if c.cell_type == "markdown":
            c.source = math.protect(c.source)
        elif c.cell_type == "code":
            for o in c.get("outputs", []):
                if "text/markdown" in o.get("data", {}):
                    o["data"]["text/markdown"] = math.protect(o["data"]["text/markdown"])
    title = _title(next((c.source for c in nb.cells if c.cell_type == "markdown"), ""), Path(rel).stem)
    title = math.restore(title) if "MATHPLACEHOLDER" not in title else re.sub(r"MATHPLACEHOLDER\d+X", "", title)
    nb.metadata["title"] = title
    from jinja2 import DictLoader

    exporter = HTMLExporter(template_name="lab", extra_loaders=[DictLoader({"course.html.j2": _NB_TEMPLATE})],
                            anchor_link_text="")
    exporter.template_file = "course.html.j2"
    body, _ = exporter.from_notebook_node(nb, resources={"metadata": {"name": title}})
    body = math.restore(body)
    page = out / "notebooks" / Path(rel).with_suffix(".html")
    page.parent.mkdir(parents=True, exist_ok=True)
    head, nav = _nav(page, out, prev_next)
    page.write_text(_insert_nav(body, head, nav))
    return page, title


def render_markdown(src: Path, out: Path, math: Math) -> tuple[Path, str]:
    """Write ``out/<src relative to the repository>.html`` from a markdown file; returns ``(page, title)``."""
    import markdown
    from markdown.extensions.toc import TocExtension

    text = src.read_text()
    title = _title(text, src.stem)
    body = markdown.markdown(math.protect(text), extensions=[
        "tables", "fenced_code", "sane_lists", "attr_list", TocExtension(slugify=lambda v, sep: _slug(v))])
    body = math.restore(body)
    title = re.sub(r"\$[^$]*\$", "", title).strip() or src.stem
    page = out / src.relative_to(ROOT).with_suffix(".html")
    page.parent.mkdir(parents=True, exist_ok=True)
    head, nav = _nav(page, out)
    doc = (f'<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
           f'<meta name="viewport" content="width=device-width, initial-scale=1.0">\n'
           f"<title>{html.escape(title)}</title>\n</head>\n<body class=\"course\">\n"
           f'<main class="course-md">\n{body}\n</main>\n</body>\n</html>\n')
    page.write_text(_insert_nav(doc, head, nav))
    return page, title


_LINK = re.compile(r'(<(?:a|img|source)\b[^>]*?\s(?:href|src)=")([^"#?]*)((?:[?#][^"]*)?)(")', re.I)


def fix_links(page: Path, src_dir: Path, out: Path, pages: dict, missing: list):
    """In ``page`` (made from a file in ``src_dir``): links to ``.md``/``.ipynb`` files that have a page point at
    it; images and other local files the page refers to are copied beside it (same relative path as in the
    repository). What does not exist is listed in ``missing``."""
    doc = page.read_text()

    def fix(m):
        url = m.group(2)
        if not url or re.match(r"^[a-z][a-z0-9+.-]*:", url, re.I) or url.startswith("/"):
            return m.group(0)
        if url.endswith(".html") and (page.parent / html.unescape(url)).is_file():  # already a page of the site
            return m.group(0)
        target = (src_dir / html.unescape(url)).resolve()
        if target.suffix in (".md", ".ipynb") and target in pages:
            new = os.path.relpath(pages[target], page.parent)
            return m.group(1) + html.escape(new) + m.group(3) + m.group(4)
        if target.is_file():
            try:
                rel = target.relative_to(ROOT)
            except ValueError:
                missing.append(f"{page.relative_to(out)}: {url} (outside the repository)")
                return m.group(0)
            dest = out / rel
            if not dest.exists():
                dest.parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(target, dest)
            new = os.path.relpath(dest, page.parent)
            return m.group(1) + html.escape(new) + m.group(3) + m.group(4)
        if target.is_dir():
            return m.group(0)
        missing.append(f"{page.relative_to(out)}: {url}")
        return m.group(0)

    page.write_text(_LINK.sub(fix, doc))


def write_index(out: Path, notebook_pages: list, doc_pages: list, study_pages: list, small: bool, stamp: str):
    def item(page, title, note=""):
        return f'<li><a href="{os.path.relpath(page, out)}">{html.escape(title)}</a>{note}</li>'

    nbs = []
    for page, title, sols in notebook_pages:
        extra = "".join(f' · <a href="{os.path.relpath(p, out)}">worked solutions</a>' for p, _ in sols)
        nbs.append(item(page, title, extra))
    mode = ("with the small sizes of the notebook tests (<code>--small</code>)" if small
            else "with every notebook's own defaults")
    body = (f"<h1>heartkit: the course</h1>\n"
            f"<p>Learned whole-heart mesh generation, re-implemented in PyTorch and taught in {len(notebook_pages)} notebooks. "
            f"Every page here was executed {mode}; the numbers and figures are those of that run.</p>\n"
            f"<h2>Notebooks</h2>\n<ol class=\"course-list\">\n{''.join(nbs)}\n</ol>\n"
            f"<h2>The study</h2>\n<ul class=\"course-list\">\n"
            f"{''.join(item(p, t) for p, t in study_pages)}\n</ul>\n"
            f"<h2>Reference</h2>\n<ul class=\"course-list\">\n{''.join(item(p, t) for p, t in doc_pages)}\n</ul>\n"
            f'<p class="course-small">Built {stamp} by <code>scripts/build_course.py</code>.</p>')
    head, nav = _nav(out / "index.html", out)
    doc = (f'<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
           f'<meta name="viewport" content="width=device-width, initial-scale=1.0">\n'
           f"<title>heartkit course</title>\n</head>\n<body class=\"course\">\n"
           f'<main class="course-md">\n{body}\n</main>\n</body>\n</html>\n')
    (out / "index.html").write_text(_insert_nav(doc, head, nav))


# --------------------------------------------------------------------------- main
def build(out: Path, small: bool, solutions: bool = True, only: set | None = None, timeout: int | None = None,
          keep: Path | None = None, reuse: Path | None = None) -> int:
    """Execute and render the course into ``out``; returns the exit status (1 when a notebook failed)."""
    t_start = time.perf_counter()
    timeout = timeout or (900 if small else 3600)
    rels = course_notebooks(solutions, only)
    if not rels:
        print("build_course: no notebook matched", file=sys.stderr)
        return 2
    if keep is not None:
        keep.mkdir(parents=True, exist_ok=True)
    if out.exists():
        shutil.rmtree(out)
    (out / "_static").mkdir(parents=True)
    (out / "_static" / "course.css").write_text(CSS)
    env = {k: v for k, v in os.environ.items() if k not in ("HEARTKIT_FAST",)}
    env.update(MPLBACKEND="Agg", VTK_DEFAULT_OPENGL_WINDOW="vtkEGLRenderWindow", PYVISTA_OFF_SCREEN="true",
               PYVISTA_JUPYTER_BACKEND="static", HEARTKIT_STATIC="1", HEARTKIT_NO_PROGRESS="1",
               PYDEVD_DISABLE_FILE_VALIDATION="1")
    if small:
        env["HEARTKIT_FAST"] = "1"
    math = Math()
    runs: list[Run] = []
    with tempfile.TemporaryDirectory(prefix="heartkit_course_") as d:
        scratch = Path(d)
        tmp = scratch / "tmp"
        tmp.mkdir()
        env.update(TMPDIR=str(tmp), TEMP=str(tmp), TMP=str(tmp))
        for rel in rels:
            if reuse is not None and (reuse / rel).exists():  # render again without executing (--reuse)
                run = Run(source=NOTEBOOKS / rel, rel=rel, executed=reuse / rel)
                runs.append(run)
                continue
            print(f"build_course: running notebooks/{rel} ...", flush=True)
            run = execute(rel, scratch, small, timeout, env)
            status = "FAILED" if run.failures else "ok"
            print(f"build_course: notebooks/{rel}: {status} in {run.seconds:.0f} s", flush=True)
            runs.append(run)
            if keep is not None and run.executed is not None:
                (keep / run.rel).parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(run.executed, keep / run.rel)
        t_exec = time.perf_counter() - t_start
        # pages: notebooks (in course order, each with prev/next), docs, study
        pages: dict[Path, Path] = {}
        main_runs = [r for r in runs if "/" not in r.rel]
        for r in runs:
            pages[r.source.resolve()] = out / "notebooks" / Path(r.rel).with_suffix(".html")
        md_sources = sorted((ROOT / "docs").glob("*.md")) + sorted((ROOT / "results" / "study").glob("*.md"))
        for s in md_sources:
            pages[s.resolve()] = out / s.relative_to(ROOT).with_suffix(".html")
        notebook_pages, titles = [], {}
        for r in runs:
            if r.executed is None:
                continue
            idx = main_runs.index(r) if r in main_runs else None
            prev_next = None
            if idx is not None:
                prev = main_runs[idx - 1] if idx > 0 else None
                nxt = main_runs[idx + 1] if idx + 1 < len(main_runs) else None
                prev_next = [("← previous", pages[prev.source.resolve()] if prev else None, prev.rel if prev else ""),
                             ("next →", pages[nxt.source.resolve()] if nxt else None, nxt.rel if nxt else "")]
            else:
                main = next((m for m in main_runs if m.rel[:2] == Path(r.rel).name[:2]), None)
                if main is not None:
                    prev_next = [("the notebook", pages[main.source.resolve()], main.rel)]
            page, title = render_notebook(r.executed, r.rel, out, math, prev_next)
            titles[r.rel] = (page, title)
        for r in main_runs:
            if r.rel in titles:
                sols = [titles[s.rel] for s in runs if "/" in s.rel and Path(s.rel).name[:2] == r.rel[:2]
                        and s.rel in titles]
                notebook_pages.append((*titles[r.rel], sols))
        doc_pages, study_pages = [], []
        for s in md_sources:
            page, title = render_markdown(s, out, math)
            (study_pages if "results" in s.relative_to(ROOT).parts else doc_pages).append((page, title))
    write_index(out, notebook_pages, doc_pages, study_pages, small, time.strftime("%Y-%m-%d %H:%M"))
    missing: list[str] = []
    for src, page in pages.items():
        if page.exists():
            fix_links(page, src.parent, out, pages, missing)
    failed = [r for r in runs if r.failures]
    total = time.perf_counter() - t_start
    print(f"build_course: {len(runs)} notebooks executed in {t_exec:.0f} s, site written in {total:.0f} s: "
          f"{out / 'index.html'}")
    for line in sorted(set(missing)):
        print(f"build_course: note: a link points at nothing in the site: {line}")
    for line in math.unread:
        print(f"build_course: math the converter did not read (shown as TeX): {line}", file=sys.stderr)
    if failed:
        print(f"\nbuild_course: {len(failed)} notebook(s) FAILED:", file=sys.stderr)
        for r in failed:
            for f in r.failures:
                print(f"\n== notebooks/{r.rel}: {f}", file=sys.stderr)
        return 1
    return 1 if math.unread else 0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--small", action="store_true",
                   help="the notebook tests' small sizes (tests/test_notebook_NN.py) and HEARTKIT_FAST=1 (CI)")
    p.add_argument("--out", type=Path, default=ROOT / "build" / "course", help="site folder (default build/course)")
    p.add_argument("--no-solutions", action="store_true", help="leave the worked solutions out")
    p.add_argument("--only", default="", help="comma-separated notebook numbers (e.g. 01,05); default all")
    p.add_argument("--timeout", type=int, default=None, help="seconds a cell may run (900 small, 3600 defaults)")
    p.add_argument("--keep", type=Path, default=None, help="also copy the executed notebooks into this folder")
    p.add_argument("--reuse", type=Path, default=None,
                   help="render the executed notebooks found in this folder (a --keep of an earlier build) "
                        "instead of running them again")
    a = p.parse_args(argv)
    only = {x.strip().zfill(2) for x in a.only.split(",") if x.strip()} or None
    return build(a.out.resolve(), a.small, solutions=not a.no_solutions, only=only, timeout=a.timeout,
                 keep=a.keep and a.keep.resolve(), reuse=a.reuse and a.reuse.resolve())


if __name__ == "__main__":
    sys.exit(main())
