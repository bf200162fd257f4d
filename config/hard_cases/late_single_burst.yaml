# Hard case 6, late times: an eruption whose first burst is at t = 1e7 s. The engine clock starts at
# the first burst, so it must give exactly the records of the same eruption moved to t = 0 (the test
# builds that copy by subtracting 1e7 from every t, which is exact), apart from the 1e7 s shift.
name: hard-late-single-burst
collisions: {enabled: true, restitution: 0.5, elastic_below: 1.0e-3}
particles:
  explicit:
    # the Fig. 4 encounter (config/fig4_encounter.yaml), 1e7 s later (1e7 + 4.8 rounds to 10000004.800000000745)
    - {t: 1.0e7, position: [0.0, 0.0, 0.0], velocity: [10.510779, 0.0, 55.004759], diameter: 0.158095, density: 1450.0}
    - {t: 10000004.8, position: [0.0, 0.0, 0.0], velocity: [28.493475, 0.0, 61.742383], diameter: 0.474285, density: 1450.0}
    # a crowded cluster, one burst at 1e7 + 2 s: several near-simultaneous contacts
    - {t: 10000002.0, position: [298.7957445960257, 0.3642748606185031, 0.0], velocity: [-4.9690362811267, 1.968314632669998, 38.43035906807627], diameter: 0.8, density: 1450.0}
    - {t: 10000002.0, position: [299.32108349548815, 0.6457286183314638, 0.0], velocity: [0.7527977072525461, -1.183056166376681, 32.41278540345318], diameter: 0.8, density: 1450.0}
    - {t: 10000002.0, position: [296.9511713588149, 2.1156352260175053, 0.0], velocity: [-0.1428967115770018, 7.566982232248304, 37.47865474752385], diameter: 0.8, density: 1450.0}
    - {t: 10000002.0, position: [300.41667079046306, -0.9861465877591593, 0.0], velocity: [4.177407613295434, -1.5188673434363607, 39.709847396742795], diameter: 0.8, density: 1450.0}
    - {t: 10000002.0, position: [299.4024580786651, 0.27893089437170765, 0.0], velocity: [-4.568011208919523, 7.029697145126173, 34.71792251199919], diameter: 0.8, density: 1450.0}
    - {t: 10000002.0, position: [299.42232961641184, 1.2162714509211674, 0.0], velocity: [-2.6741155084755936, 2.3028218272602152, 31.486278785509796], diameter: 0.8, density: 1450.0}
    - {t: 10000002.0, position: [300.817862657243, -1.5661893588237037, 0.0], velocity: [-5.511204326755416, -1.7813027530008096, 30.60825675350266], diameter: 0.8, density: 1450.0}
    - {t: 10000002.0, position: [300.82991734533095, 0.032506675499013885, 0.0], velocity: [1.5283394885068573, 0.2739084762846772, 33.93842291230825], diameter: 0.8, density: 1450.0}
    - {t: 10000002.0, position: [300.0421940091497, 1.5787336202902478, 0.0], velocity: [-0.5493925128105974, -2.2861416180866336, 32.09029511287428], diameter: 0.8, density: 1450.0}
    - {t: 10000002.0, position: [299.6674107900608, -1.1246089439514333, 0.0], velocity: [5.641896825954504, -3.535693283332381, 31.755201249798876], diameter: 0.8, density: 1450.0}
    - {t: 10000002.0, position: [299.5411615312824, 0.9750206189205473, 0.0], velocity: [-0.8042941931209608, -2.8737243749341896, 32.579298836009755], diameter: 0.8, density: 1450.0}
    - {t: 10000002.0, position: [299.4738119806058, 1.4600440817488503, 0.0], velocity: [-2.9339458769891342, -0.2739832164224809, 33.16083817335317], diameter: 0.8, density: 1450.0}
