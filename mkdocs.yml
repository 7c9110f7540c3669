# The docs site: `make docs` builds it into site/ (mkdocs-material, the `docs` extra).
site_name: coilbot
site_description: Steer magnetic microrobots across a planar coil array with dynamic programming and reinforcement learning
docs_dir: docs
site_dir: site
strict: true
hooks:
  - docs/hooks/sphinx_roles.py
exclude_docs: |
  hooks/

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy

markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true

plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            show_submodules: true
            show_root_heading: true
            show_root_full_path: true
            heading_level: 2
            members_order: source
            merge_init_into_class: true

nav:
  - Home: index.md
  - MDP file format: mdp-format.md
  - Walkthrough: walkthrough.md
  - Hardware: hardware.md
  - Lab dashboard: lab.md
  - Wire protocol: protocol.md
  - Lecture errata: lecture_errata.md
  - API reference:
      - Overview: api/index.md
      - coilbot.layout: api/layout.md
      - coilbot.physics: api/physics.md
      - coilbot.actuation: api/actuation.md
      - coilbot.mdp: api/mdp.md
      - coilbot.planning: api/planning.md
      - coilbot.tabular: api/tabular.md
      - coilbot.envs: api/envs.md
      - coilbot.deep: api/deep.md
      - coilbot.hardware: api/hardware.md
      - coilbot.boardfile: api/boardfile.md
      - coilbot.control: api/control.md
      - coilbot.lab: api/lab.md
      - coilbot.experiments: api/experiments.md
      - coilbot.bench: api/bench.md
      - coilbot.sweep: api/sweep.md
      - Utilities: api/utilities.md
