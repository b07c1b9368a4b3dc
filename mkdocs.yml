site_name: hmapsearch
site_description: Search for a moving target with a team of UAVs over a hospitability map.
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
hooks:
  - docs/hooks.py
exclude_docs: |
  hooks.py
  tutorials/*.py
  tutorials/rl/*.py
markdown_extensions:
  - tables
  - toc:
      permalink: true
  - admonition
  - pymdownx.superfences
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: google
            docstring_options:
              warn_missing_types: false
              warn_unknown_params: false
            show_source: false
            show_root_heading: true
            heading_level: 2
            members_order: source
            filters: ["!^_"]
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Concepts:
      - The model: concepts/model.md
      - Density models: concepts/density-models.md
      - Planners: concepts/planners.md
      - Clocks, P and T: concepts/clocks.md
      - Limited communication: concepts/comms.md
  - How-to guides:
      - Reproduce the paper: how-to/reproduce.md
      - Write a scenario: how-to/scenario.md
      - Run a sweep: how-to/sweep.md
      - Write a planner: how-to/planner.md
      - Add a density model: how-to/density-model.md
      - Run on Dask: how-to/dask.md
      - Study scalability (1-64 UAVs, 56²-512² maps): how-to/scale.md
      - Build a map from GIS layers: how-to/gis-map.md
      - Plan a field mission and re-plan: how-to/field-mission.md
      - Use the RL environment: how-to/rl-env.md
  - Tutorials:
      - tutorials/index.md
      - From a scenario to a figure: tutorials/scenario_to_figure.md
      - A policy trained with Stable-Baselines3: tutorials/rl-policy.md
  - Results: results.md
  - Reference:
      - Configuration keys: keys.md
      - Command line: reference/cli.md
      - Python API: reference/api.md
      - Output files: reference/outputs.md
      - Architecture: reference/architecture.md
      - Trust and safety: reference/trust.md
  - Performance: performance.md
