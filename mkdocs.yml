site_name: anc — the coconut dance, reproducible
site_description: O. Chang's autonomous robots and behaviour initiators, rerun, played and extended
repo_url: ""
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  font: false          # no web fonts: the site builds and reads offline
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
  palette:
    primary: brown
    accent: green
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Playing and studies: playing.md
  - The model: model.md
  - The experiments: experiments.md
  - Results: results.md
  - Partners: partners.md
  - Sweeps, clusters and CMA-ES: sweeps.md
  - Speed and cores: speed.md
  - A world you configure: world.md
  - The Gymnasium env: env.md
  - Faults: faults.md
  - Tutorial (a notebook): tutorial.md
  - Python API: api.md
  - Architecture: architecture.md
  - Changelog: changelog.md
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: sphinx
            show_source: false
            heading_level: 3
