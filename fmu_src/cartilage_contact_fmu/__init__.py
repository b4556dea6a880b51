"""FMI side of CartilageContact: the interface table, the pythonfmu slave,
the model-description completion and the FMU build.

Kept free of imports on purpose: the FMU carries this package (``__init__``
and :mod:`cartilage_contact_fmu.interface` only) in its resources, and the
slave imports nothing else from it.  Build with
:func:`cartilage_contact_fmu.build.build_all`.
"""
