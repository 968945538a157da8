# The docs site: `mkdocs build --strict` (run by `make test`) or `mkdocs serve`. Built offline:
# the pages are docs/*.md; code and schemas are included from the repository (pymdownx.snippets),
# the API reference is read from the sources (mkdocstrings), so nothing is written twice.
site_name: tamp-core
site_description: Task and motion planning in clutter, with pluggable planners, grounders and motion backends
docs_dir: docs
site_dir: site
theme:
  name: readthedocs
  navigation_depth: 3
nav:
  - Home: index.md
  - Quick start: quickstart.md
  - Concepts: concepts.md
  - Reference:
      - Pipelines: pipelines.md
      - Optimization grounders: grounders.md
      - The tamp command: cli.md
      - File formats: formats.md
      - Reliability: reliability.md
      - JSON Schemas: schemas.md
      - Problem families: families.md
      - Motion backends: motion.md
      - The HTML viewer: viewer.md
      - API: api.md
  - Extending:
      - Plugins: plugins.md
      - Write your own grounder: write-a-grounder.md
      - Write a motion backend: write-a-motion-backend.md
      - The testing kit: testing-kit.md
  - Benchmarks:
      - tamp bench: benchmark.md
      - Results: results.md
      - Results notebook: notebook.md
  - Design notes: design-notes.md
hooks:
  - mkdocs_hooks.py  # tables taken from the code: component options, built-in pipelines, --help
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [., examples/grid-grounder]
          options:
            # pydantic models list their fields with type, default and description
            extensions:
              - griffe_pydantic: {schema: false}
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            merge_init_into_class: true
            show_signature_annotations: true
            separate_signature: true
            docstring_section_style: list
markdown_extensions:
  - toc:
      permalink: true
  - admonition
  - tables
  - attr_list
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
