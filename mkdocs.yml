site_name: mrta
site_description: Plan fleets of mobile robots for pickup-and-delivery work
repo_name: mrta
docs_dir: docs
site_dir: site
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences:
      custom_fences:
        - name: mermaid
          class: mermaid
          format: !!python/name:pymdownx.superfences.fence_code_format
  - pymdownx.details

hooks:
  - docs/hooks/reference.py

plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            filters: ["!^_"]
            show_signature_annotations: true
            separate_signature: true
            heading_level: 2

exclude_docs: |
  hooks/

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Instances and plans: formats.md
  - Solvers: solvers.md
  - Objectives and fleets: objectives.md
  - Pareto fronts: pareto.md
  - The MILP models: milp.md
  - Online dispatch: dispatch.md
  - Maps: maps.md
  - Simulation: simulation.md
  - ROS 2 export: export.md
  - HTTP service and live page: serve.md
  - ROS 2 dispatcher node: ros.md
  - VDA 5050 master over MQTT: vda5050.md
  - Durable state: store.md
  - Benchmarks and results: benchmarks.md
  - Li & Lim benchmark: lilim.md
  - Ten thousand tasks: scale.md
  - Benchmark sweeps: sweeps.md
  - Command line: cli.md
  - Robustness and limits: robustness.md
  - API reference:
      - mrta: api/index.md
      - mrta.solvers: api/solvers.md
      - mrta.sim: api/sim.md
      - mrta.ros: api/ros.md
      - mrta.bench: api/bench.md
      - mrta.dispatch: api/dispatch.md
      - mrta.serve: api/serve.md
      - mrta.vda5050: api/vda5050.md
  - Development: development.md
