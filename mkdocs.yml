site_name: deg
site_description: Dielectric elastomer generator cycles, their limits and their best designs
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
plugins:
  - search
  - gen-files:
      scripts:
        - docs/gen_pages.py
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: sphinx
            show_source: false
            show_root_heading: true
            members_order: source
            filters: ["!^_"]
nav:
  - Getting started: index.md
  - Concepts:
      - The model: model.md
      - Cycle shapes and the envelope: cycles.md
      - Cycles in time: rate.md
  - How-to guides:
      - Read the failure limits: howto/limits.md
      - Choose a cycle shape: howto/shapes.md
      - Pure-shear and uniaxial strips: howto/loading-modes.md
      - Balloons and inflated diaphragms: howto/pressure.md
      - Fit your film from raw data: howto/fit.md
      - Optimise a design: howto/optimise.md
      - Sweep, on one machine or a cluster: howto/sweep.md
      - Run cycles in time: howto/in-time.md
      - Propagate uncertainty: howto/uncertainty.md
  - Gallery:
      - gallery/index.md
      - gallery/seed_cycle.md
      - gallery/compare_shapes.md
      - gallery/priming_sweep.md
      - gallery/pure_shear_prestretch.md
      - gallery/diaphragm_cycle.md
  - Notebook: examples/optimise_a_design.md
  - Reference:
      - Configuration and materials: reference/configuration.md
      - Python API (guide): api.md
      - Python API: reference/api.md
      - Command line: reference/cli.md
exclude_docs: |
  gen_pages.py
  __pycache__/
