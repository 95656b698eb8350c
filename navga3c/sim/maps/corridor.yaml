# The default map: a corridor circuit like the paper's Fig. 3 (10 x 10 m, corridors 1.2 m wide).
# Two loops share a middle corridor; two side branches end blind. Each stretch of wall has its own
# colour so that places can be told apart from the camera image.
# Format: docs/maps.md. '.' is floor, an arrow (^ > v <) is the start cell and heading, every other
# character is a wall cell coloured by the legend. Row 0 of the grid is the north (+y) edge.
name: corridor
cell_size: 0.4
wall_height: 1.0
legend:
  R: [0.80, 0.18, 0.16]  # north wall, red
  B: [0.15, 0.30, 0.80]  # south wall, blue
  Y: [0.90, 0.80, 0.15]  # west wall, yellow
  G: [0.20, 0.65, 0.25]  # east wall, green
  P: [0.55, 0.25, 0.65]  # north-west block, purple
  O: [0.95, 0.50, 0.10]  # south-west block, orange
  C: [0.15, 0.75, 0.80]  # north-east block, cyan
  W: [0.50, 0.50, 0.55]  # south-east block, grey
grid: |
  YRRRRRRRRRRRRRRRRRRRRRRRG
  Y.......................G
  Y.......................G
  Y.......................G
  Y...PPPPPPP...CCCCCCC...G
  Y...PPPPPPP...CCCCCCC...G
  Y...PPPPPPP...CCCCCCC...G
  Y...PPPPPPP...CCCCCCC...G
  Y.......PPP...CCCCCCC...G
  Y.......PPP...CCCCCCC...G
  Y.......PPP...CCCCCCC...G
  Y...PPPPPPP...CCCCCCC...G
  Y...OOOOOOO...WWWWWWW...G
  Y...OOOOOOO...WWWWWWW...G
  Y...OOOOOOO...WWWWWWW...G
  Y...OOOOOOO...WWW.......G
  Y...OOOOOOO...WWW.......G
  Y...OOOOOOO...WWW.......G
  Y...OOOOOOO...WWWWWWW...G
  Y...OOOOOOO...WWWWWWW...G
  Y...OOOOOOO...WWWWWWW...G
  Y.......................G
  Y.^.....................G
  Y.......................G
  YBBBBBBBBBBBBBBBBBBBBBBBG
