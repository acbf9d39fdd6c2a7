"""The per-frame tracking reference, one module per stage, mirroring native_plugin/src/<stage>/:

    segment   colour LUT from the bundle's GMMs, classified inside per-section ROIs
    region    the connected regions that may be the prop, ranked (and the depth rules that pass
              clutter over), prop-sized parts of regions merged with clutter (parted by colour,
              depth steps and creases); after the fits, the one to follow
    crop      the square around the centroid, resized: the network's input
    network   ONNX Runtime: rotation (from the crop's ray and an SO(3) projection) and weights
    position  the predicted mesh placed by the segmented depth
    refine    section-labelled ICP against the segmented depth, with the flip search
    agreement how well a fitted pose explains its region: the choice among regions, the confidence
    tracker   the stages assembled per candidate region (a region trimmed to the fitted prop and
              fitted again), and the state carried between frames

The native tracker is held to these by golden data (`python -m vrprop.track.golden`).
Modules are imported by name (`from vrprop.track.tracker import Tracker`): props.bundle needs
track.crop, and the tracker needs props.bundle.
"""
