site_name: GLIDE
site_description: >-
  Ground PDDL plan symbols to table-top instances from eye-tracking demonstrations,
  and hand the grounded plan to a robot.
docs_dir: docs
strict: true

# a link to a missing page or heading fails the strict build
validation:
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

# the generator scripts live beside the pages they write, but are not pages themselves
exclude_docs: |
  /scripts/

theme:
  name: material
  features:
    - navigation.sections
    - navigation.indexes
    - navigation.top
    - content.code.copy
    - search.highlight

markdown_extensions:
  - admonition
  - attr_list
  - def_list
  - footnotes
  - md_in_html
  - tables
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.highlight
  - pymdownx.inlinehilite
  - pymdownx.superfences

plugins:
  - search
  - gen-files:
      scripts:
        - docs/scripts/gen_api_pages.py
        - docs/scripts/gen_cli_reference.py
        - docs/scripts/gen_schemas.py
        - docs/scripts/gen_changelog.py
        - docs/scripts/gen_layers.py
  - literate-nav:
      nav_file: SUMMARY.md
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            docstring_section_style: table
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_signature_annotations: true
            separate_signature: true
            show_symbol_type_heading: true
            show_symbol_type_toc: true
            members_order: source
            merge_init_into_class: true
            filters: ["!^_"]
            heading_level: 1
            summary: true

nav:
  - Home: index.md
  - User guide:
      - Installing: guide/installing.md
      - Writing a task: guide/tasks.md
      - Grounding a demonstration: guide/grounding.md
      - Grounding while the person works: guide/live.md
      - Importing recordings: guide/importing.md
      - 3D gaze from the scene video: guide/gaze3d.md
      - Learning appearance: guide/appearance.md
      - Execution on a robot: guide/execution.md
      - ROS 2 and MoveIt: guide/ros2.md
      - Evaluation and fitting: guide/evaluation.md
      - The Python API: guide/python-api.md
  - Reference:
      - Command line: reference/cli.md
      - Python API: reference/api/
      - Model parameters: reference/parameters.md
      - File formats: reference/file-formats.md
      - JSON schemas: reference/schemas/
  - Design:
      - Layers and import order: design/layers.md
      - Inference: design/inference.md
      - Reliability: design/reliability.md
  - Benchmarks: benchmarks.md
  - Coverage of the classical domains: coverage.md
  - Changes: changelog.md
