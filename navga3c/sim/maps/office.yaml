# An office floor (12.8 x 8 m): a hallway with four rooms on each side, doors 1.2 m wide, desks.
# Format: docs/maps.md.
name: office
cell_size: 0.4
wall_height: 1.0
legend:
  Y: [0.85, 0.80, 0.60]  # outer walls, beige
  G: [0.30, 0.60, 0.35]  # north rooms, green
  B: [0.30, 0.40, 0.75]  # south rooms, blue
  R: [0.55, 0.30, 0.15]  # desks, brown
  P: [0.60, 0.30, 0.60]  # cabinet, purple
grid: |
  YYYYYYYYYYYYYYYYYYYYYYYYYYYYYYYY
  Y.......G.......G.......G......Y
  Y.......G.......G.......G......Y
  Y.......G..RRR..G.......G......Y
  Y.......G..RRR..G.......G......Y
  Y.......G.......G.......G......Y
  Y.......G.......G.......G......Y
  YGG...GGGGG...GGGGG...GGGGG...GY
  Y..............................Y
  Y.>............................Y
  Y..............................Y
  YBBB...BBBBB...BBBBB...BBBB...BY
  Y.......B.......B.......B......Y
  Y.......B.......B.......B......Y
  Y..PP...B.......B.......B..RRR.Y
  Y..PP...B.......B.......B..RRR.Y
  Y.......B.......B.......B......Y
  Y.......B.......B.......B......Y
  Y.......B.......B.......B......Y
  YYYYYYYYYYYYYYYYYYYYYYYYYYYYYYYY
