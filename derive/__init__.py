"""eomgen's derivations: robot descriptions to symbolic equations of motion with SymPy.

The pipeline's stages are its subpackages and modules: tables (the robot inputs), core,
dynamics, then model, and after it export (the one bridge to eomgen.codegen), verify,
analysis, present, identify and the cli. The names a user needs are re-exported by the
package `eomgen` itself (importing any module of eomgen runs that face, which imports
them all); this package's own namespace stays empty, so that no stage imports it.
"""
