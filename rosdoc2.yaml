## rosdoc2 configuration (rosdoc2 build --package-path .): the package's Sphinx project is docs/
## (docs/conf.py, Markdown pages through myst-parser); its API page documents the ROS-free core
## with autodoc, so rosdoc2's sphinx-apidoc pass (which would write .rst files into docs/) is off.
type: 'rosdoc2 config'
version: 1

---

settings: {
    never_run_sphinx_apidoc: true,
}
builders:
    - sphinx: {
        name: 'escvs_ros',
        sphinx_sourcedir: 'docs',
      }
