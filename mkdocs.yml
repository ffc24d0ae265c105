site_name: tsmdob
site_description: Robust force control of tendon-sheath mechanisms (after C. Lee, Actuators 14 (2025) 320)
repo_url: https://github.com/tsmdob/tsmdob
docs_dir: docs
site_dir: site
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
nav:
  - Home: index.md
  - Tutorials:
      - Reproduce Figure 4: tutorials/reproduce.md
      - Analyze a design: tutorials/analyze.md
      - Why the DOB hunts: tutorials/limit_cycles.md
      - Compare and design controllers: tutorials/controllers.md
      - Sweeps on a Dask cluster: tutorials/sweeps.md
      - Fast runs and engine paths: tutorials/speed.md
      - Sampled-data control and C export: tutorials/hardware.md
      - Controller and plant FMUs in closed loop: tutorials/fmu.md
      - Identification from rig logs: tutorials/identification.md
  - Gallery: generated/gallery
  - API reference:
      - Overview: api/index.md
      - tsmdob.params: api/params.md
      - tsmdob.capstan: api/capstan.md
      - tsmdob.plant: api/plant.md
      - tsmdob.control: api/control.md
      - tsmdob.robust: api/robust.md
      - tsmdob.sim: api/sim.md
      - tsmdob.scenario: api/scenario.md
      - tsmdob.sweep: api/sweep.md
      - tsmdob.design: api/design.md
      - tsmdob.identify: api/identify.md
      - tsmdob.plots and tsmdob.codegen: api/output.md
  - Architecture: architecture.md
plugins:
  - search
  - gallery:
      examples_dirs: docs/gallery_src
      gallery_dirs: docs/generated/gallery
      filename_pattern: /plot_
      within_subsection_order: FileNameSortKey
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            members_order: source
            filters: ["!^_"]
            show_root_heading: true
            heading_level: 2
            merge_init_into_class: true
markdown_extensions:
  - admonition
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: [docs]
      check_paths: true
exclude_docs: |
  make_*.py
  examples/
  gallery_src/
  designs/
  controllers_table.md
