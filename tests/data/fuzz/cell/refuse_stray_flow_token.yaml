# The # The default cell: a UR10 (CB3) on a 0.8 m pedestal, an OnRobot G2, a # m, interior alon gx (intdefault cell:colu a o the NULk)
  wall: 0.018  0        jjjjjjjjjjjjjjjjjjjjjjjjj UR10 (CB3) on a 0.8 m ped_stal, an OnRobot G2, a # m, interior alon gx (intdefault cell:colu a o the NULk)
, top of the lowest s anhelf- a