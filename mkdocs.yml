site_name: nonholo-envs
site_description: >-
  Gymnasium environments, analytic controllers and SB3 agents for the nonholonomic systems of
  "Control of the motion of nonholonomic systems" (disk-rod-rotors, articulated crane)
repo_name: nonholo-envs
docs_dir: docs
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
  palette:
    - scheme: default
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            heading_level: 2
            members_order: source
            show_signature_annotations: true
            separate_signature: true
            merge_init_into_class: true
hooks:
  - docs/hooks.py
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.snippets:
      base_path: [.]
      check_paths: true
nav:
  - Home: index.md
  - Install: install.md
  - Environments:
      - Overview: envs/index.md
      - DiskTrack: envs/disk-track.md
      - DiskPointToPoint: envs/disk-point-to-point.md
      - CraneTransport: envs/crane-transport.md
      - Batched vector envs: envs/vector.md
  - Plants and integration: plants.md
  - Controllers: controllers.md
  - Reproductions: reproduce.md
  - Training and agents: training.md
  - Compare: compare.md
  - Benchmark: benchmark.md
  - Performance: performance.md
  - Command line: cli.md
  - API reference: api.md
  - Development: development.md
  - Changelog: changelog.md
  - History:
      - Agents, run by run: history/agents.md
      - Performance work: history/performance.md
exclude_docs: |
  hooks.py
