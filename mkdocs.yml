# The docs site: `mkdocs build --strict` (CI runs it in .ci/run); the pages are docs/*.md and
# the API reference docs/api/*.md, generated from the docstrings by mkdocstrings.
site_name: pcs-sym
docs_dir: docs
site_dir: site
strict: true
theme:
  name: mkdocs
nav:
  - Home: README.md
  - Reference:
      - Configuration (TOML): configuration.md
      - Command line: cli.md
      - Conventions: conventions.md
      - Equations: math.md
  - Guide:
      - Rods: rods.md
      - Rigid bodies: bodies.md
      - Closed chains: constraints.md
      - Simulation: simulation.md
      - Control: control.md
      - MPC: mpc.md
      - Code generation: codegen.md
      - Identification: identification.md
      - Contact and reach: contact.md
      - Branches: branches.md
      - Sweeps: sweeps.md
      - Visualization and interop: visualization.md
  - Validation: validation.md
  - Benchmarks: benchmarks.md
  - Extending:
      - Extending: extending.md
      - Adding a controller: extending-controllers.md
  - API reference:
      - Overview: api/index.md
      - Models: api/model.md
      - Simulation: api/simulate.md
      - Statics and continuation: api/statics.md
      - Controllers: api/control.md
      - Strain bases: api/bases.md
      - Cache: api/cache.md
      - Errors: api/errors.md
      - OCP: api/ocp.md
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            members_order: source
            filters: ["!^_"]
validation:
  nav:
    omitted_files: warn
    not_found: warn
    absolute_links: warn
  links:
    not_found: warn
    absolute_links: warn
    unrecognized_links: warn
    anchors: warn
