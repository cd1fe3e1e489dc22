"""Sphinx configuration of the quadtraj documentation (``make docs``)."""

from __future__ import annotations

import os
import shutil
import sys
import tempfile
from pathlib import Path

import quadtraj

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

project = "quadtraj"
author = "the quadtraj authors"
copyright = "2026, the quadtraj authors"
release = version = quadtraj.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.intersphinx",
    "sphinx.ext.mathjax",
    "numpydoc",
    "sphinx_gallery.gen_gallery",
]

exclude_patterns = ["_build", "**.ipynb_checkpoints"]
templates_path = ["_templates"]
html_theme = "pydata_sphinx_theme"
html_title = f"quadtraj {release}"
html_theme_options = {"navigation_with_keys": False, "show_toc_level": 2}
html_static_path: list[str] = []

# autosummary writes one page per public name (docs/generated/, not committed)
autosummary_generate = True
autosummary_imported_members = True
autodoc_default_options = {"members": True, "inherited-members": False}
autodoc_typehints = "none"  # numpydoc sections carry the types, with units and shapes

# numpydoc: the docstrings' sections; class members are listed by autosummary's pages
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

intersphinx_mapping: dict[str, tuple[str, None]] = {}  # no network at build time

# the numbered examples, run and rendered with their output and figures
_FIGURES = Path(tempfile.mkdtemp(prefix="quadtraj-docs-figures-"))


def _written_figures(block, block_vars, gallery_conf):
    """Scraper for the PNG files an example writes into its ``--out`` folder."""
    from sphinx_gallery.scrapers import figure_rst

    found = sorted(_FIGURES.glob("*.png"))
    paths = []
    for png, target in zip(found, block_vars["image_path_iterator"], strict=False):
        shutil.move(str(png), target)
        paths.append(target)
    return figure_rst(paths, gallery_conf["src_dir"])


sphinx_gallery_conf = {
    "examples_dirs": str(ROOT / "examples"),
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/\d\d_",  # run every numbered example
    "within_subsection_order": "FileNameSortKey",  # 01, 02, ... as numbered
    "ignore_pattern": r"__init__\.py",
    "image_scrapers": ("matplotlib", _written_figures),
    # examples that take an output folder write their files (and figures) there
    "reset_argv": lambda gallery_conf, script_vars: (
        ["--out", str(_FIGURES)]
        if Path(script_vars["src_file"]).name.startswith("01_")
        else [str(_FIGURES / "files")]
        if Path(script_vars["src_file"]).name.startswith("04_")
        else []
    ),
    "download_all_examples": False,
    "remove_config_comments": True,
    "abort_on_example_error": True,
    "plot_gallery": "True",
}

os.environ.setdefault("MPLBACKEND", "Agg")


#: The public subpackages, each with its own ``__all__`` (what users call beyond the top).
SUBPACKAGES = (
    "planning",
    "io",
    "vehicle",
    "control",
    "sim",
    "plotting",
    "experiments",
    "interop",
    "editor",
    "cli",
)


def _kind(obj) -> str:
    import inspect

    if inspect.isclass(obj) and issubclass(obj, Exception):
        return "Errors"
    if inspect.isclass(obj):
        return "Classes"
    return "Functions" if callable(obj) else "Presets"


def _autosummary(module: str, names, title_char: str) -> list[str]:
    """Autosummary blocks of ``names`` of ``module``, grouped by kind."""
    import importlib

    mod = importlib.import_module(module)
    groups: dict[str, list[str]] = {"Functions": [], "Classes": [], "Errors": [], "Presets": []}
    for name in names:
        groups[_kind(getattr(mod, name))].append(name)
    lines = [f".. currentmodule:: {module}", ""]
    for title, found in groups.items():
        if not found:
            continue
        lines += [title, title_char * len(title), "", ".. autosummary::"]
        lines += ["   :toctree: generated/", ""]
        lines += [f"   {n}" for n in sorted(found, key=str.lower)] + [""]
    return lines


def _write_api_page() -> None:
    """docs/api.rst: autosummaries of ``quadtraj.__all__`` and of each subpackage's rest."""
    import importlib

    lines = [
        "API reference",
        "=============",
        "",
        "What users call: everything importable from the top-level package",
        "(``quadtraj.__all__``), then what each subpackage adds (its ``__all__``). The words",
        "are those of the :doc:`glossary`. Units are SI, frames world ENU and body FLU,",
        "quaternions ``xyzw``.",
        "",
        "The top level",
        "-------------",
        "",
    ]
    lines += _autosummary("quadtraj", quadtraj.__all__, "~")
    top = set(quadtraj.__all__)
    for sub in SUBPACKAGES:
        module = f"quadtraj.{sub}"
        rest = [n for n in importlib.import_module(module).__all__ if n not in top]
        if rest:
            title = f"``{module}``"
            lines += [title, "-" * len(title), "", *_autosummary(module, rest, "~")]
    text = "\n".join(lines)
    page = HERE / "api.rst"
    if not page.exists() or page.read_text() != text:
        tmp = page.with_suffix(".rst.tmp")
        tmp.write_text(text)
        os.replace(tmp, page)


_write_api_page()  # before autosummary reads it
# sphinx-gallery's settings hold functions, which Sphinx cannot pickle: rebuild each time
suppress_warnings = ["config.cache"]
