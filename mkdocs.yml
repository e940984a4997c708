# The documentation site: `mkdocs serve` (live, http://127.0.0.1:8000) or
# `mkdocs build --strict` (into site/; scripts/test.sh runs it, so a broken link, a missing
# snippet or a docstring griffe cannot read fails CI).
site_name: NeuroCERIL
site_description: >-
  Imitation learning by hypothetico-deductive causal inference on a programmable
  attractor neural network
repo_name: neuroceril
docs_dir: docs
site_dir: site
strict: true
# the build's own code and the example sources are not pages
exclude_docs: |
  hooks/
  examples/*.py

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Tutorial: tutorial.md
  - Formats: formats.md
  - The machine:
      - The engine and the LISP: machine.md
      - Arithmetic and ordered tables: machine-extensions.md
  - The inference program: inference.md
  - Imitation on the machine: imitation.md
  - Experiments:
      - Table 1 and its figures: experiments/index.md
      - Short- and long-term memory: experiments/memory.md
      - Interleaved and unordered: experiments/interleaving.md
      - Cost against length, speed: experiments/scaling.md
      - Benchmark results: experiments/results.md
  - ROS: ros.md
  - API reference:
      - api/index.md
      - neuroceril.formats: api/formats.md
      - neuroceril.vm: api/vm.md
      - neuroceril.inference: api/inference.md
      - neuroceril.robot: api/robot.md
      - neuroceril.experiments: api/experiments.md
      - neuroceril.cli: api/cli.md
  - Development: development.md

hooks:
  # benchmarks/results/ as pages (listed, and embedded where a page asks), and the
  # README files of demos/, kb/ and ros/ shown where a page includes them
  - docs/hooks/embed.py
  # `<!-- api: PACKAGE -->`: every module of a stage package, from its docstrings
  - docs/hooks/api.py
  # `<!-- table1 -->`: the battery's pinned counts (tests/data/table1_counts.csv)
  - docs/hooks/table1.py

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
  - pymdownx.snippets:
      # `--8<-- "docs/examples/reverse.lisp"`: paths from the repository's top
      base_path: ["."]
      check_paths: true

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [python]
          options:
            # The docstrings are prose ("Take X; return Y"), with Sphinx roles in some
            # module docstrings; google style reads the prose as it is, and the extension
            # turns the roles into cross-references.
            docstring_style: google
            extensions:
              - docs/hooks/sphinx_roles.py
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_object_full_path: false
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            filters: ["!^_"]
            heading_level: 2
            show_submodules: false
            merge_init_into_class: true

# `mkdocs serve` rebuilds when these change too (benchmarks/results/ too, when it is
# there: docs/hooks/embed.py)
watch:
  - python/neuroceril
  - docs/hooks
  - tests/data/table1_counts.csv
  - demos/README.md
  - kb/README.md
  - ros/README.md

# a link to a page or an anchor that is not there fails the strict build
validation:
  omitted_files: info
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
