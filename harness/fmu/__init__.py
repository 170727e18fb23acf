"""The FMU plumbing the harness's jobs share: the FMU file (``archive``), what its model description allows
(``checks``), one instance driven through fmpy (``slave``) and scenarios run into result files (``runner``)."""
