# The documentation site: `pip install -e ".[docs]"`, then `mkdocs serve` (preview) or
# `mkdocs build --strict` (the site in site/; a broken link or a page missing from the
# navigation fails the build).
site_name: offshore-awe-cosim
site_description: Co-simulation of a pumping airborne-wind-energy kite on a moored spar buoy
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - search.highlight
    - content.code.copy
markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.arithmatex:
      generic: true
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.inlinehilite
plugins:
  - search
  # the tutorials (jupytext scripts) as pages; `AWE_DOCS_EXECUTE=true mkdocs build` runs
  # them and shows their output and figures (a few minutes), the default shows the code
  - mkdocs-jupyter:
      include: ["tutorials/*.py"]
      execute: !ENV [AWE_DOCS_EXECUTE, false]
      include_source: true
extra_javascript:
  - javascripts/mathjax.js
  - https://cdn.jsdelivr.net/npm/mathjax@3/es5/tex-mml-chtml.js
validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn
nav:
  - Home: index.md
  - The model: model.md
  - Units:
      - Kite unit: kite_unit.md
      - Platform unit: platform.md
  - Co-simulation:
      - Master and schemes: cosimulation.md
      - Coupling study: coupling.md
      - FMUs: fmus.md
      - Native FMUs: native_fmus.md
      - Interoperability: interoperability.md
  - Tutorials:
      - An onshore flight and its spectra: tutorials/onshore_flight.py
      - The kite on the spar in wave A: tutorials/coupled_wave_a.py
      - A pumping cycle offshore: tutorials/pumping_offshore.py
  - Results:
      - The paper's study: study_report.md
      - Names of results: results.md
  - Reference:
      - Scenario parameters: parameters.md
      - Architecture: architecture.md
      - Reliability: reliability.md
      - Glossary: glossary.md
