# Classic (non-learned) estimators: no backbone; instantiates to None.
# width is kept so that a budget narrowing backbone.width composes here too.
_target_: ablate.model.backbone.no_backbone
width: 1.0
