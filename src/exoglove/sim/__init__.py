"""The MuJoCo scene: MyoHand on its arm mount over the table, one YCB object."""
