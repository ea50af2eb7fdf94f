## rosdoc2 configuration (rosdoc2 build --package-path .): the package's Sphinx project is docs/
## (docs/conf.py, Markdown pages through myst-parser); its API page documents the ROS-free core
## with autodoc, so rosdoc2's sphinx-apidoc pass (which would write .rst files into docs/) is off.
## The master document is docs/index.rst: rosdoc2 writes its own index.rst when there is none.
## Checked with rosdoc2 from its main branch: the build succeeds; its remaining warnings come
## from the standard documents rosdoc2 adds itself (README.md with its repository-relative
## links, and its __links/__standards pages, which are in no toctree of this project).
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
