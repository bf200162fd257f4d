# Hard case 1, grazing: 13 independent pairs whose closest approach is R1 + R2 times (1 + eps),
# eps = +-1e-9, +-1e-11 ... +-1e-15 and 0, in random 3-D orientations (|dr| / (R1+R2) = 200 at ejection).
# Both members of a pair leave at t = 0, so their relative motion is linear; pairs are 100 m apart and
# never meet each other. The test decides every pair in exact rational arithmetic from these very
# floats and compares with the engine's decision. Generated once with numpy seed 20240601.
name: hard-grazing
gravity: 9.81
collisions: {enabled: true, restitution: 1.0, elastic_below: 1.0e-3}
particles:
  explicit:
    # pair 0: closest approach = sigma * (1 - 1e-09) (as designed; the test recomputes it exactly)
    - {t: 0.0, position: [34.23941633658937, -11.351380460505919, 24.770761388862198], velocity: [7.8729103534553815, 5.702863342516828, 27.655936804812452], diameter: 0.1, density: 2500.0}
    - {t: 0.0, position: [50.0, 0.0, 20.0], velocity: [0.0, 0.0, 30.0], diameter: 0.1, density: 2500.0}
    # pair 1: closest approach = sigma * (1 + 1e-09) (as designed; the test recomputes it exactly)
    - {t: 0.0, position: [133.49112061557886, -11.20539507635301, 18.61941220724693], velocity: [8.247937430521608, 5.617654526013092, 30.643028590783693], diameter: 0.1, density: 2500.0}
    - {t: 0.0, position: [150.0, 0.0, 20.0], velocity: [0.0, 0.0, 30.0], diameter: 0.1, density: 2500.0}
    # pair 2: closest approach = sigma * (1 - 1e-11) (as designed; the test recomputes it exactly)
    - {t: 0.0, position: [268.83169072283437, 6.359609916779865, 22.220987669013304], velocity: [-9.399180749759324, -3.2267062571522596, 28.884756545229607], diameter: 0.1, density: 2500.0}
    - {t: 0.0, position: [250.0, 0.0, 20.0], velocity: [0.0, 0.0, 30.0], diameter: 0.1, density: 2500.0}
    # pair 3: closest approach = sigma * (1 + 1e-11) (as designed; the test recomputes it exactly)
    - {t: 0.0, position: [332.5552429095068, 9.492170694697306, 22.364137381037047], velocity: [8.698055509274097, -4.789715893006422, 28.81574832832365], diameter: 0.1, density: 2500.0}
    - {t: 0.0, position: [350.0, 0.0, 20.0], velocity: [0.0, 0.0, 30.0], diameter: 0.1, density: 2500.0}
    # pair 4: closest approach = sigma * (1 - 1e-12) (as designed; the test recomputes it exactly)
    - {t: 0.0, position: [451.00985586222293, 0.4031739679679066, 39.97066954033056], velocity: [-0.5270273639923307, -0.15673833621829136, 20.0151276797566], diameter: 0.1, density: 2500.0}
    - {t: 0.0, position: [450.0, 0.0, 20.0], velocity: [0.0, 0.0, 30.0], diameter: 0.1, density: 2500.0}
    # pair 5: closest approach = sigma * (1 + 1e-12) (as designed; the test recomputes it exactly)
    - {t: 0.0, position: [538.4880861931014, -13.652518971648615, 29.005252147014588], velocity: [5.728666197046216, 6.862625818578576, 25.518175541478808], diameter: 0.1, density: 2500.0}
    - {t: 0.0, position: [550.0, 0.0, 20.0], velocity: [0.0, 0.0, 30.0], diameter: 0.1, density: 2500.0}
    # pair 6: closest approach = sigma * (1 - 1e-13) (as designed; the test recomputes it exactly)
    - {t: 0.0, position: [640.9646948787477, 17.768786447634287, 18.37411884067753], velocity: [4.559514479426415, -8.861462689873896, 30.827832536128998], diameter: 0.1, density: 2500.0}
    - {t: 0.0, position: [650.0, 0.0, 20.0], velocity: [0.0, 0.0, 30.0], diameter: 0.1, density: 2500.0}
    # pair 7: closest approach = sigma * (1 + 1e-13) (as designed; the test recomputes it exactly)
    - {t: 0.0, position: [766.6004976107376, 7.921107229002916, 12.145731138894572], velocity: [-8.321549293502295, -3.9601346326845563, 33.881900442672865], diameter: 0.1, density: 2500.0}
    - {t: 0.0, position: [750.0, 0.0, 20.0], velocity: [0.0, 0.0, 30.0], diameter: 0.1, density: 2500.0}
    # pair 8: closest approach = sigma * (1 - 1e-14) (as designed; the test recomputes it exactly)
    - {t: 0.0, position: [867.9948361858357, -3.709629280079506, 12.098448174610597], velocity: [-9.018504595993424, 1.8458308359698992, 33.90633887124865], diameter: 0.1, density: 2500.0}
    - {t: 0.0, position: [850.0, 0.0, 20.0], velocity: [0.0, 0.0, 30.0], diameter: 0.1, density: 2500.0}
    # pair 9: closest approach = sigma * (1 + 1e-14) (as designed; the test recomputes it exactly)
    - {t: 0.0, position: [931.0651992553587, -4.793325209330296, 24.30201745676742], velocity: [9.451123317645036, 2.4287903202072916, 27.8143088930195], diameter: 0.1, density: 2500.0}
    - {t: 0.0, position: [950.0, 0.0, 20.0], velocity: [0.0, 0.0, 30.0], diameter: 0.1, density: 2500.0}
    # pair 10: closest approach = sigma * (1 - 1e-15) (as designed; the test recomputes it exactly)
    - {t: 0.0, position: [1038.7738009950704, -16.19840904214902, 16.59500361161097], velocity: [5.643226340893584, 8.0859268499575, 31.664867394894014], diameter: 0.1, density: 2500.0}
    - {t: 0.0, position: [1050.0, 0.0, 20.0], velocity: [0.0, 0.0, 30.0], diameter: 0.1, density: 2500.0}
    # pair 11: closest approach = sigma * (1 + 1e-15) (as designed; the test recomputes it exactly)
    - {t: 0.0, position: [1130.1593489671072, -0.7261894440870864, 17.5852090189276], velocity: [9.925002098705232, 0.38181831240999325, 31.161270044823823], diameter: 0.1, density: 2500.0}
    - {t: 0.0, position: [1150.0, 0.0, 20.0], velocity: [0.0, 0.0, 30.0], diameter: 0.1, density: 2500.0}
    # pair 12: closest approach = sigma * (1 + 0e+00) (as designed; the test recomputes it exactly)
    - {t: 0.0, position: [1268.606659661931, 7.332537525988958, 19.809974593712035], velocity: [-9.292103585897193, -3.6950920421673645, 30.055729246073753], diameter: 0.1, density: 2500.0}
    - {t: 0.0, position: [1250.0, 0.0, 20.0], velocity: [0.0, 0.0, 30.0], diameter: 0.1, density: 2500.0}
