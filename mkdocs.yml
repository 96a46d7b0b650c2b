# The docs site: `mkdocs build --strict` (tests/test_docs.py builds it too). Offline: no plugin
# fetches anything at build time. The reference pages are generated from the code by the hooks
# in docs/hooks.py (the config schema, the argparse parser, the exit codes, the module map) and
# by mkdocstrings (the Python API, from the docstrings).
site_name: redundancy
site_description: Resolve the kinematic redundancy of robot arms along a path while avoiding obstacles (Khadem 1988, on Pinocchio and coal)
docs_dir: docs
strict: true
exclude_docs: |
  *.py

theme:
  name: material
  features:
    - navigation.sections
    - navigation.indexes
    - navigation.top
    - content.code.copy
    - search.highlight
  palette:
    - scheme: default
      primary: blue grey
      accent: indigo

hooks:
  - docs/hooks.py

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            show_symbol_type_heading: true
            members_order: source
            merge_init_into_class: true
            separate_signature: true
            show_signature_annotations: true
            filters: ["!^_"]
            heading_level: 2
            extensions:
              - docs/griffe_roles.py

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

markdown_extensions:
  - admonition
  - attr_list
  - def_list
  - footnotes
  - tables
  - toc:
      permalink: true
  - pymdownx.arithmatex:   # \( \) and \[ \] kept verbatim; docs/hooks.py turns them into MathML
      generic: true
  - pymdownx.details
  - pymdownx.highlight
  - pymdownx.inlinehilite
  - pymdownx.superfences


extra_css:
  - stylesheets/extra.css

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Concepts: concepts.md
  - Schemes:
      - schemes/index.md
      - global-costate: schemes/global-costate.md
      - dp: schemes/dp.md
      - direct: schemes/direct.md
      - least-norm: schemes/least-norm.md
      - gradient-projection: schemes/gradient-projection.md
      - maciejewski-klein: schemes/maciejewski-klein.md
      - damped-least-squares: schemes/damped-least-squares.md
      - task-priority: schemes/task-priority.md
      - qp-dampers: schemes/qp-dampers.md
  - Guides:
      - Scenes: guides/scenes.md
      - From a planner: guides/planner.md
      - Outputs and the verdict: guides/outputs.md
      - Sweeps and clusters: guides/sweeps.md
  - Reference:
      - Configuration: reference/config.md
      - Command line: reference/cli.md
      - Python API: reference/api.md
  - Reproducing the thesis: thesis.md
  - Benchmarks: benchmarks.md
  - Architecture: architecture.md
