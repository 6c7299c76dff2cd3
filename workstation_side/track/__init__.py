"""``heeler track``: heeler's perception over recorded footage, for researchers (docs/track.md).

:mod:`.sources` reads a video, an image folder or a bag as frames; :mod:`.loop` runs them in order through
the workstation's perception stage (the per-frame loop bench/tud_loop.py runs too); :mod:`.annotate`,
:mod:`.results` and :mod:`.truth` write the annotated video, the TargetStates and the ground-truth shares.
"""
