# Binder (repo2docker) builds from this folder: Python, the CPU build of torch and the
# dependencies here, then postBuild installs the package itself. Keep the pins equal to
# constraints-cpu.txt and pyproject.toml (tests/test_env.py checks).
name: skelrepro-binder
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - --extra-index-url https://download.pytorch.org/whl/cpu
      - torch==2.13.0
      - numpy
      - pandas
      - matplotlib
      - scipy
      - tqdm
      - jupyterlab
