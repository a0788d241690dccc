site_name: ehl-jax
site_description: Differentiable mean-field elastohydrodynamics of rough, soft line contacts in JAX
repo_name: ehl-jax
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  make_home.py
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: null
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            members_order: source
            filters: ["!^_"]
            show_signature_annotations: false
            separate_signature: true
nav:
  - Home: index.md
  - Physics and design decisions: design_decisions.md
  - Flow factors against Patir–Cheng: factors_vs_patir_cheng.md
  - API:
      - Cases and presets: api/case.md
      - Roughness: api/roughness.md
      - Contact mechanics: api/contact.md
      - Flow and friction factors: api/factors.md
      - Tables: api/tabulate.md
      - Line contact: api/line_contact.md
      - Steady solver: api/steady.md
      - Transient solver: api/transient.md
      - Kinematics: api/kinematics.md
      - Lubricant rheology: api/rheology.md
      - Friction and observables: api/friction.md
      - Fitting and design: api/fitting.md
      - Sweeps: api/sweeps.md
      - Reference solutions: api/reference.md
      - Command line, figures, files: api/cli.md
