# Jupyter Book 1.x configuration: `make book` (jupyter-book build . -W)
title: "portdock: docking a USV with an improved Double DQN"
author: the portdock authors
copyright: "2026"
logo: ""
only_build_toc_files: true
exclude_patterns:
  - .venv/*
  - .venv/**
  - .venv*
  - .venv-*/*
  - .venv-*/**
  - _build/*
  - "**/.ipynb_checkpoints/*"
  - README.md
  - tests/*
  - benchmarks/*
  - tools/*
  - .pytest_cache/*
  - "**/__pycache__/*"
  - "__pycache__/*"
  # the book's Sphinx extension sits in book/_static (sphinx.local_extensions below) but
  # is not copied into the html output
  - portdock_html.py

execute:
  execute_notebooks: cache
  timeout: 600
  allow_errors: false
  stderr_output: show

# the references (book/bibliography.md): sphinxcontrib-bibtex, which Jupyter Book loads
bibtex_bibfiles:
  - book/references.bib

parse:
  myst_enable_extensions:
    - dollarmath
    - amsmath
    - colon_fence

html:
  use_repository_button: false
  use_issues_button: false
  use_edit_page_button: false
  home_page_in_navbar: true
  favicon: book/_static/favicon.ico

launch_buttons:
  notebook_interface: classic
  binderhub_url: ""
  colab_url: ""
  thebe: false

# Everything a page loads comes from the build (no CDN, no network when building or
# reading): MathJax 3 from the sphinx-mathjax-offline package (copied to
# _static/mathjax), the book's own JavaScript and CSS from book/_static (click a figure to
# enlarge it; a note where a live widget would be). Widgets are shown as that note only:
# the ipywidgets manager would come from a CDN and expects MathJax 2; the chapters show a
# static version of what their widgets draw (a figure, or in chapter 9 controls over data
# precomputed at build time, portdock.plotting.lab). `make browser`
# checks every page in headless Chromium, online and offline.
sphinx:
  extra_extensions:
    - sphinx-mathjax-offline
  local_extensions:
    portdock_html: book/_static
  config:
    # a fixed first look: without it the theme logs "Got invalid theme mode" on a first visit
    html_context:
      default_mode: light
    html_static_path: ["book/_static"]
    # /favicon.ico too: the redirecting index.html has no icon link, and a browser asks for it
    html_extra_path: ["book/_static/favicon.ico"]
    html_css_files: ["portdock.css"]
    html_js_files: ["portdock.js"]
    nb_ipywidgets_js: {}
    # build warnings (e.g. a missing glue key) stay on the page, where `make browser` finds them
    keep_warnings: true
    html_show_copyright: false
    nb_execution_show_tb: true
    nb_merge_streams: true
    numfig: true
    # anchors for headings down to ###, so a page can link to another's section:
    # [chapter 8](08_improved_learner.ipynb#how-much-help-the-learner-needs) (the preface's tables)
    myst_heading_anchors: 3
    # {cite:t} gives "Author (year)", {cite:p} "(Author, year)"
    bibtex_reference_style: author_year
    suppress_warnings: ["mystnb.unknown_mime_type"]
