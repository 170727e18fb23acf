"""The FMU plumbing the harness's jobs share: the FMU file (``archive``), what its model description allows
(``checks``), one instance driven through fmpy (``slave``), scenarios run into result files (``runner``) and the
natural frequencies of the gearbox an FMU stands for (``modes``).

Layer: fmu (the FMU plumbing). Uses: nothing of the project.
"""
