# Jupyter Book 1.x configuration: `make book` (jupyter-book build . -W)
title: "portdock: docking a USV with an improved Double DQN"
author: the portdock authors
copyright: "2026"
logo: ""
only_build_toc_files: true
exclude_patterns:
  - .venv/*
  - _build/*
  - "**/.ipynb_checkpoints/*"
  - README.md
  - tests/*
  - benchmarks/*
  - tools/*
  - .pytest_cache/*
  - "**/__pycache__/*"

execute:
  execute_notebooks: cache
  timeout: 600
  allow_errors: false
  stderr_output: show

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

launch_buttons:
  notebook_interface: classic
  binderhub_url: ""
  colab_url: ""
  thebe: false

sphinx:
  config:
    html_show_copyright: false
    nb_execution_show_tb: true
    nb_merge_streams: true
    numfig: true
    suppress_warnings: ["mystnb.unknown_mime_type"]
