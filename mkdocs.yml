site_name: yarn_env
site_description: 3D ANCF yarn simulator and Gymnasium environment for robotic yarn piecing through a guide hook
docs_dir: docs
site_dir: site
theme:
  name: mkdocs
# the generator of the scene-key reference is a script, not a page
exclude_docs: |
  gen_scene_keys.py
markdown_extensions:
  - toc:
      permalink: true
  - tables
  - fenced_code
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
nav:
  - Home: index.md
  - Using it:
      - Command line, scenes and installation: usage.md
      - Beyond one machine: parallel.md
  - Model:
      - The model and its choices: model.md
      - The paper's cases: paper-cases.md
      - Solvers: solvers.md
      - Contact with rigid bodies: contact.md
  - Environment and agents:
      - The environment: environment.md
      - Agents: agents.md
      - Winding onto the bobbin: winding.md
  - Measurements:
      - Accuracy: accuracy.md
      - Speed: speed.md
      - Robustness: robustness.md
  - Architecture and extending: architecture.md
  - Reference:
      - Scene keys: reference/scene_keys.md
      - Benchmark method: bench/README.md
