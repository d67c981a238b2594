# conda alternative to `make venv`:
#   conda env create -f environment.yml && conda activate hexswarm
# The dependencies come from pyproject.toml (the one list): conda provides Python and pip, and pip
# installs the project with its extras.
name: hexswarm
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - -e ".[dev]"
