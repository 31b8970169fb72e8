# The docs site: `mkdocs build --strict` (CI runs it in .ci/run); the pages are docs/*.md.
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
