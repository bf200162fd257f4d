# Hard case 5, extreme mass ratios: 7 pairs of 2 m bombs whose densities differ by 1e-9 ... 1e9
# (so masses do: 1e-9 ... 1e9), the lighter one approaching the heavier one off-centre. Pairs are
# 200 m apart; the lighter is listed first in even pairs and second in odd ones (eq. 8 both ways).
# Also a 1 mm / 20 m encounter at 300 m/s in scale_extremes.yaml (mass ratio ~1e-13).
name: hard-mass-ratio
collisions: {enabled: true, restitution: 0.5, elastic_below: 1.0e-3}
particles:
  explicit:
    # pair 0: m_first / m_second = 1e-9
    - {t: 0.0, position: [-6.212396671264705, -10.259534864093279, 0.3848012101251152], velocity: [3.2323319070520085, 5.470581391793531, 39.84051131473398], diameter: 2.0, density: 3e-06}
    - {t: 0.0, position: [0.0, 0.0, 0.0], velocity: [0.0, 0.0, 40.0], diameter: 2.0, density: 3000.0}
    # pair 1: m_first / m_second = 1e6
    - {t: 0.0, position: [200.0, 0.0, 0.0], velocity: [0.0, 0.0, 40.0], diameter: 2.0, density: 3000.0}
    - {t: 0.0, position: [193.1733632032197, -9.694085634913217, 1.8497928932219527], velocity: [3.90375331127772, 4.928873450210027, 38.70510495417979], diameter: 2.0, density: 0.003}
    # pair 2: m_first / m_second = 1e-3
    - {t: 0.0, position: [393.8357732261648, 10.292433087526401, 0.261016128860706], velocity: [2.562472934185719, -5.171325401608302, 39.52052414353622], diameter: 2.0, density: 3.0}
    - {t: 0.0, position: [400.0, 0.0, 0.0], velocity: [0.0, 0.0, 40.0], diameter: 2.0, density: 3000.0}
    # pair 3: m_first / m_second = 1e0
    - {t: 0.0, position: [600.0, 0.0, 0.0], velocity: [0.0, 0.0, 40.0], diameter: 2.0, density: 3000.0}
    - {t: 0.0, position: [590.6658666232784, -7.238515214364598, 2.116093475483149], velocity: [4.833080229466822, 3.6003318156047244, 38.76512388484864], diameter: 2.0, density: 3000.0}
    # pair 4: m_first / m_second = 1e3
    - {t: 0.0, position: [805.005446096734, 10.140167089781434, 4.01528588820326], velocity: [-2.579742086276635, -5.364307751703918, 37.94041048843977], diameter: 2.0, density: 3000000.0}
    - {t: 0.0, position: [800.0, 0.0, 0.0], velocity: [0.0, 0.0, 40.0], diameter: 2.0, density: 3000.0}
    # pair 5: m_first / m_second = 1e-6
    - {t: 0.0, position: [1000.0, 0.0, 0.0], velocity: [0.0, 0.0, 40.0], diameter: 2.0, density: 3000.0}
    - {t: 0.0, position: [988.0017517108233, 0.19252743570612008, 0.07050657962132985], velocity: [5.907822819300781, -0.41064166938913377, 39.84588961104741], diameter: 2.0, density: 3000000000.0}
    # pair 6: m_first / m_second = 1e9
    - {t: 0.0, position: [1192.4760917219044, -9.343165280672054, 0.3099463838307341], velocity: [3.429149157680388, 5.022671470689492, 40.060003104846786], diameter: 2.0, density: 3000000000000.0}
    - {t: 0.0, position: [1200.0, 0.0, 0.0], velocity: [0.0, 0.0, 40.0], diameter: 2.0, density: 3000.0}
