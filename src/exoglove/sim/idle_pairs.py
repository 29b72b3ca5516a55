"""Hand body pairs that never came into contact in the executable grasps (measured, not assumed).

:data:`IDLE_HAND_BODY_PAIRS` are the 152 pairs of MyoHand / arm-mount bodies that MuJoCo would collide
(both have colliding geoms, neither is the other's parent, myodm does not exclude them: 191 in all) none of whose
geom pairs ever came within the contact margin (1 mm) in any substep of: the computed-muscle-control
feed-forward alone (action 0 of ``models/manipulation/005_tomato_soup_can``'s task: positioner mount, grip
contacts), 10 trials (seeds 0-9, the evaluation's 0.01 rad reset noise) on each of the six executable
references of ``runs/refs-exec`` (master chef can, sugar box, tomato can, two each), and that model's
policy, 10 trials on each of the two tomato-can references — 74157 substeps in all. The other 39 pairs
(neighbouring fingers, the thumb on the index and middle finger) did come near and keep their contacts.

Excluding these pairs (``PhysicsConfig.exclude_idle_hand_pairs``) leaves those rollouts' contacts as they
were; a motion that brings such a pair together (e.g. the thumb tip onto the little finger) would pass
through instead. Made by ``benchmarks/profile_physics.py`` (``hand_self_pairs_never_in_contact_bodies``).
"""

IDLE_HAND_BODY_PAIRS: tuple[tuple[str, str], ...] = (
    ("distal_thumb", "distph4"), ("distal_thumb", "distph5"), ("distal_thumb", "fifthmc"), ("distal_thumb", "firstmc"),
    ("distal_thumb", "fourthmc"), ("distal_thumb", "midph4"), ("distal_thumb", "midph5"), ("distal_thumb", "proxph3"),
    ("distal_thumb", "proxph4"), ("distal_thumb", "proxph5"), ("distal_thumb", "radius"), ("distal_thumb", "secondmc"),
    ("distal_thumb", "thirdmc"), ("distal_thumb", "ulna"), ("distph2", "distph4"), ("distph2", "distph5"),
    ("distph2", "fifthmc"), ("distph2", "fourthmc"), ("distph2", "midph5"), ("distph2", "proxph2"),
    ("distph2", "proxph4"), ("distph2", "proxph5"), ("distph2", "radius"), ("distph2", "secondmc"),
    ("distph2", "thirdmc"), ("distph2", "ulna"), ("distph3", "distph5"), ("distph3", "fifthmc"),
    ("distph3", "fourthmc"), ("distph3", "proxph3"), ("distph3", "proxph4"), ("distph3", "proxph5"),
    ("distph3", "radius"), ("distph3", "secondmc"), ("distph3", "thirdmc"), ("distph3", "ulna"),
    ("distph4", "fifthmc"), ("distph4", "firstmc"), ("distph4", "fourthmc"), ("distph4", "midph2"),
    ("distph4", "proximal_thumb"), ("distph4", "proxph2"), ("distph4", "proxph4"), ("distph4", "proxph5"),
    ("distph4", "radius"), ("distph4", "secondmc"), ("distph4", "thirdmc"), ("distph4", "ulna"),
    ("distph5", "fifthmc"), ("distph5", "firstmc"), ("distph5", "fourthmc"), ("distph5", "midph2"),
    ("distph5", "proximal_thumb"), ("distph5", "proxph2"), ("distph5", "proxph3"), ("distph5", "proxph4"),
    ("distph5", "proxph5"), ("distph5", "radius"), ("distph5", "secondmc"), ("distph5", "thirdmc"),
    ("distph5", "ulna"), ("fifthmc", "firstmc"), ("fifthmc", "fourthmc"), ("fifthmc", "midph2"),
    ("fifthmc", "midph3"), ("fifthmc", "midph4"), ("fifthmc", "midph5"), ("fifthmc", "proximal_thumb"),
    ("fifthmc", "proxph2"), ("fifthmc", "proxph3"), ("fifthmc", "proxph4"), ("fifthmc", "radius"),
    ("fifthmc", "secondmc"), ("fifthmc", "thirdmc"), ("fifthmc", "ulna"), ("firstmc", "fourthmc"),
    ("firstmc", "midph2"), ("firstmc", "midph3"), ("firstmc", "midph4"), ("firstmc", "midph5"),
    ("firstmc", "proxph2"), ("firstmc", "proxph3"), ("firstmc", "proxph4"), ("firstmc", "proxph5"),
    ("firstmc", "secondmc"), ("firstmc", "thirdmc"), ("firstmc", "ulna"), ("fourthmc", "midph2"),
    ("fourthmc", "midph3"), ("fourthmc", "midph4"), ("fourthmc", "midph5"), ("fourthmc", "proximal_thumb"),
    ("fourthmc", "proxph2"), ("fourthmc", "proxph3"), ("fourthmc", "proxph5"), ("fourthmc", "radius"),
    ("fourthmc", "secondmc"), ("fourthmc", "thirdmc"), ("fourthmc", "ulna"), ("midph2", "midph5"),
    ("midph2", "proxph4"), ("midph2", "proxph5"), ("midph2", "radius"), ("midph2", "secondmc"),
    ("midph2", "thirdmc"), ("midph2", "ulna"), ("midph3", "proximal_thumb"), ("midph3", "radius"),
    ("midph3", "secondmc"), ("midph3", "thirdmc"), ("midph3", "ulna"), ("midph4", "proximal_thumb"),
    ("midph4", "proxph2"), ("midph4", "radius"), ("midph4", "secondmc"), ("midph4", "thirdmc"),
    ("midph4", "ulna"), ("midph5", "proximal_thumb"), ("midph5", "proxph2"), ("midph5", "proxph3"),
    ("midph5", "radius"), ("midph5", "secondmc"), ("midph5", "thirdmc"), ("midph5", "ulna"),
    ("proximal_thumb", "proxph3"), ("proximal_thumb", "proxph4"), ("proximal_thumb", "proxph5"), ("proximal_thumb", "radius"),
    ("proximal_thumb", "thirdmc"), ("proximal_thumb", "ulna"), ("proxph2", "proxph4"), ("proxph2", "proxph5"),
    ("proxph2", "radius"), ("proxph2", "thirdmc"), ("proxph2", "ulna"), ("proxph3", "proxph5"),
    ("proxph3", "radius"), ("proxph3", "secondmc"), ("proxph3", "ulna"), ("proxph4", "radius"),
    ("proxph4", "secondmc"), ("proxph4", "thirdmc"), ("proxph4", "ulna"), ("proxph5", "radius"),
    ("proxph5", "secondmc"), ("proxph5", "thirdmc"), ("proxph5", "ulna"), ("radius", "secondmc"),
    ("radius", "thirdmc"), ("secondmc", "thirdmc"), ("secondmc", "ulna"), ("thirdmc", "ulna"),
)
