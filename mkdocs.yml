site_name: quadsmc
site_description: Adaptive second-order terminal backstepping sliding-mode control of quadrotors - reproduction, analysis and fast simulation
docs_dir: docs
site_dir: out/site
strict: true
# included into pages by pymdownx.snippets, not pages of their own
exclude_docs: |
  generated/*.md

theme:
  name: material
  # system fonts: Material's default loads Roboto from Google Fonts, which fails offline
  font: false
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
  palette:
    primary: indigo

markdown_extensions:
  - tables
  - admonition
  - attr_list
  - toc:
      permalink: true
  - pymdownx.arithmatex:
      generic: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true

# MathJax ships with the site (tools/docs_hooks.py copies it from the docs extra's
# django-static-mathjax): the site loads nothing from the network.
hooks:
  - tools/docs_hooks.py

extra_javascript:
  - javascripts/mathjax.js
  - javascripts/mathjax/tex-svg.js

plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            members_order: source
            merge_init_into_class: true
            show_signature_annotations: true
            separate_signature: false
            filters: ["!^_"]

nav:
  - Getting started: index.md
  - Tutorials:
      - Reproduce the paper: tutorials/reproduce-paper.md
      - Compare controllers: tutorials/compare.md
      - Tune a baseline: tutorials/tune.md
      - Monte Carlo study: tutorials/montecarlo.md
      - Figure-eight on the realistic plant: tutorials/figure-eight.md
  - Theory:
      - Derivation (eqs. 1-63): derivation.md
      - The paper's errata (E1-E17): errata.md
      - The mutation harness: mutants.md
  - Guides:
      - Architecture: architecture.md
      - Comparing controllers: comparison.md
      - Realistic flight: realistic.md
      - Flight code: flight.md
      - Choosing the gains: gains.md
      - RotorPy adapter: rotorpy.md
      - Performance: performance.md
      - Studies on a cluster: cluster.md
  - API reference:
      - quadsmc: api/index.md
      - Scenarios: api/scenario.md
      - Simulation and results: api/simulation.md
      - Metrics: api/metrics.md
      - Controllers: api/controllers.md
      - Comparison and tuning: api/comparison.md
      - Monte Carlo: api/montecarlo.md
      - Interoperability and reports: api/interop.md
