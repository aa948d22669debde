site_name: jaxtrip
site_description: Heave-compensated tripping on floating drilling rigs, simulated and designed in JAX
docs_dir: docs
site_dir: site
strict: true
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Your own well: own-well.md
  - Reading the outputs: outputs.md
  - Physics and validation: physics.md
  - Engines:
      - Sweep: engines/sweep.md
      - Tune: engines/tuning.md
      - Reference design: engines/design.md
      - MPD: engines/mpd.md
      - Operability: engines/operability.md
      - Trip plan: engines/plan.md
  - The Python face: python.md
  - Reference:
      - API: reference/api.md
      - Params: reference/params.md
      - Commands: reference/cli.md
  - Committed results: results.md
  - Development: development.md
hooks:
  - docs/hooks.py
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: null
            show_source: false
            show_root_heading: true
            heading_level: 3
            members_order: source
            filters: ["!^_"]
markdown_extensions:
  - tables
  - toc:
      permalink: true
