# Class of a traffic actor. The paper (Li et al., IROS 2020) detects vehicles; the
# vehicle sub-classes come from the simulator's and nuScenes' labels.
uint8 UNKNOWN = 0
uint8 CAR = 1
uint8 VAN = 2
uint8 TRUCK = 3
uint8 BUS = 4
# Not vehicles: in ground truth only, so that a detection on a person or a bicycle is known to
# be on a labelled object (the detector reports vehicles, UNKNOWN to BUS).
uint8 PEDESTRIAN = 5
uint8 CYCLIST = 6

uint8 value
