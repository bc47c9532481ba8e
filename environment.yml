# conda users: `conda env create -f environment.yml && conda activate heartkit`
# Same dependencies as pyproject.toml (pip users: `make install` or `pip install -e ".[dev]"`).
# torch comes from pip and is pinned: an unpinned torch pulls a multi-GB CUDA build.
name: heartkit
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - numpy>=1.26,<3
  - scipy>=1.11
  - nibabel>=5.2
  - scikit-image>=0.22
  - tqdm>=4.66
  - matplotlib>=3.8
  - pyyaml>=6
  - threadpoolctl>=3.1,<4
  - ipywidgets=8.1.9
  - jupyterlab>=4.2,<5
  - ipykernel>=6.29
  - pytest>=8
  - pip:
      - torch==2.13.0
      - libigl==2.6.3
      - vtk==9.7.2
      - pyvista[jupyter]==0.49.3
      - trame==4.0.0
      - trame-client==4.1.4
      - trame-server==4.1.0
      - trame-vtk==2.11.17
      - trame-vuetify==3.3.0
      - pytest-timeout>=2.3
      - pytest-xdist>=3.5
      - playwright>=1.40
      - nbclient>=0.10
      - nbformat>=5.10
      - cholespy==2.2.0
      - -e .
