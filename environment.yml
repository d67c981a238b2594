# conda alternative to `make venv`:
#   conda env create -f environment.yml && conda activate hexswarm
# Keep in sync with pyproject.toml (the source of truth).
name: hexswarm
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  # runtime
  - numpy>=1.26
  - scipy>=1.11
  - numba>=0.59
  - scikit-learn>=1.4
  - pandas>=2.1
  - matplotlib>=3.8
  - tqdm>=4.66
  - joblib>=1.3
  # notebooks
  - jupyterlab>=4.0
  - papermill>=2.5
  - ipykernel>=6.29
  - nbconvert>=7.10
  # test / cluster
  - pytest>=8
  - nbval>=0.11
  - distributed>=2024.1
  - pip:
      - -e .
