# A 5 x 5 maze of 1.2 m cells with 0.4 m walls (8.4 x 8.4 m); each quadrant has its own wall colour.
# Format: docs/maps.md.
name: maze
cell_size: 0.4
wall_height: 1.0
legend:
  R: [0.80, 0.18, 0.16]
  G: [0.20, 0.65, 0.25]
  B: [0.15, 0.30, 0.80]
  Y: [0.90, 0.80, 0.15]
grid: |
  RRRRRRRRRRGGGGGGGGGGG
  R...........G.......G
  R.>.........G.......G
  R...........G.......G
  RRRRRRRRR...G...G...G
  R...........G...G...G
  R...........G...G...G
  R...........G...G...G
  R...RRRRRRGGG...G...G
  R...R.......G...G...G
  B...B.......Y...Y...Y
  B...B.......Y...Y...Y
  B...B...B...Y...YYYYY
  B...B...B...Y.......Y
  B...B...B...Y.......Y
  B...B...B...Y.......Y
  B...B...B...YYYYY...Y
  B.......B...........Y
  B.......B...........Y
  B.......B...........Y
  BBBBBBBBBBYYYYYYYYYYY
