site_name: truck-suspension
site_description: Active suspension design on the nonlinear truck of Simeon, Grupp, Führer and Rentrop (1994)
repo_url: https://github.com/truck-suspension/truck-suspension
edit_uri: ""
docs_dir: docs
site_dir: site
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight
  palette:
    primary: blue grey

markdown_extensions:
  - admonition
  - attr_list
  - def_list
  - footnotes
  - tables
  - toc:
      permalink: true
  - pymdownx.arithmatex:
      generic: true
  - pymdownx.details
  - pymdownx.highlight
  - pymdownx.superfences

extra_javascript:
  - javascripts/mathjax.js
  - https://cdn.jsdelivr.net/npm/mathjax@3/es5/tex-mml-chtml.js

hooks:
  - docs/hooks.py

plugins:
  - search
  - mkdocs-jupyter:
      execute: false
      include_source: true
      ignore_h1_titles: true
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            members_order: source
            heading_level: 2
            merge_init_into_class: true
            separate_signature: true
            show_signature_annotations: true
            filters: ["!^_"]

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - The truck: truck.md
  - User guide:
      - Roads: guides/roads.md
      - The realistic loop: guides/realistic-loop.md
      - Designing each controller family: guides/controllers.md
      - Your own controller: guides/own-design.md
      - Comparing controllers: guides/compare.md
      - Frequency responses: guides/frequency.md
      - Studies: guides/studies.md
      - Tuning: guides/tuning.md
      - Robustness: guides/robustness.md
      - "Exports: MATLAB/Octave, C, FMU": guides/exports.md
      - The command line: guides/command-line.md
  - Tutorials:
      - 1 The truck and its modes: notebooks/01_truck_and_modes.ipynb
      - 2 A first controller (LQR): notebooks/02_first_controller_lqr.ipynb
      - 3 The realistic loop: notebooks/03_realistic_loop.ipynb
      - 4 Preview and MPC: notebooks/04_preview_and_mpc.ipynb
      - 5 Your own controller: notebooks/05_own_controller.ipynb
      - 6 Studies: notebooks/06_studies.ipynb
      - 7 Robustness and tuning: notebooks/07_robustness_and_tuning.ipynb
      - 8 Exports: notebooks/08_exports.ipynb
  - Numerics:
      - The DAE formulations: numerics/dae-formulations.md
      - DAE effects (notebook): notebooks/numerics/dae_formulations.ipynb
  - Results:
      - The main comparison: results/comparison.md
      - Other scenarios: results/scenarios.md
      - Robustness: results/robustness.md
      - Over road seeds: results/seeds.md
  - Benchmarks: benchmarks.md
  - Architecture: architecture.md
  - API reference:
      - suspension: api/suspension.md
      - controllers: api/controllers.md
      - scenarios: api/scenarios.md
  - Changelog: changelog.md

# the site's own tools and the notebooks' scratch files are not pages
exclude_docs: |
  /generate_results.py
  /hooks.py
  /results/data/**/stdout.txt
  /results/data/**/run.json
  /results/data/**/*.md
  notebooks/_output/
  notebooks/README.md
  .ipynb_checkpoints/

validation:
  anchors: warn
  unrecognized_links: warn
