"""The HoloWeb object model (spec chapters 3-10): the authoring API of hwtool."""
