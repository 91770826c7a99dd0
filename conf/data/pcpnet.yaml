# The official PCPNet release (pclouds.zip), unpacked into root; only checked, never written.
name: pcpnet
kind: pcpnet
root: ../shared/data/pclouds
