# One tracked bomb in one thermal frame.

int64 track_id                    # track identity, stable across the frames of one track
float64 u                         # image column [px] (pixel centres at integers, as in CameraInfo)
float64 v                         # image row [px]
float32 temperature               # peak brightness temperature [K]; NaN when unknown
float32 apparent_diameter         # apparent diameter [px]; NaN when unknown
