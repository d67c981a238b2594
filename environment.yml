# conda alternative to `make venv`:
#   conda env create -f environment.yml && conda activate hexswarm
# The versions come from requirements.lock (exact pins, made by `make lock` from pyproject.toml's
# ranges): conda provides Python and pip, pip installs the locked versions and then the project.
name: hexswarm
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - -r requirements.lock
      - -e .
