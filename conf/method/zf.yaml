# The paper's ideal benchmark without RIS: ZF directions on W, power over users by water-filling or equally.
name: zf
power_allocation: waterfilling
