site_name: coordchart
site_description: Minimum-time collision-free motion of two SCARA arms on designated paths, by the coordination chart
docs_dir: docs
site_dir: site
strict: true
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

nav:
  - Home: index.md
  - Concepts: concepts.md
  - Command line: cli.md
  - Scenario file and outputs: SCENARIO.md
  - How it works: how-it-works.md
  - Execution in a real cell: execution.md
  - Jerk limits and smoothing: jerk.md
  - ROS 2 export: ros2.md
  - Cell studies: studies.md
  - Benchmarks: benchmarks.md
  - Python API: api.md

theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
  palette:
    - scheme: default
      toggle:
        icon: material/brightness-7
        name: dark mode
    - scheme: slate
      toggle:
        icon: material/brightness-4
        name: light mode

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences

plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          options:
            docstring_style: numpy
            show_source: false
            # The package is the repository root, whatever its folder is called: griffe finds it by
            # importing it (static search looks for a folder named coordchart).
            force_inspection: true
            show_root_heading: true
            members_order: source

exclude_docs: |
  make_pictures.py
