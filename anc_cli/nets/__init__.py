"""The controller's neural building blocks (SPEC §3, §4): the sigmoid MLP and its trainer, the
n-flop, and the four pretrained nets (timing, wave, position, presence) with their data."""
