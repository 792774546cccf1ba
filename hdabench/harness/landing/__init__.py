"""The ``landing`` track: HDA in the loop (:mod:`.plan`: what is fixed before a flight;
:mod:`.fly`: the decision loop; the guidance model is :mod:`hdabench.model.flight`)."""
