# For users with conda/mamba and internet access. The project's own machines have no conda:
# CI installs with pip (see README). pyproject.toml stays the one list of dependencies.
name: skelrepro
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - --extra-index-url https://download.pytorch.org/whl/cpu
      - torch==2.13.0  # keep equal to constraints-cpu.txt
      - -e .[test,cluster]
