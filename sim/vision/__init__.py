"""The paper's vision-based runway pose estimator (§II.A), on OpenCV, stage by stage:

* :mod:`.localise`   rough localisation of the runway (replaceable; default: predicted from
  the previous frame);
* :mod:`.frame`      what the estimator reads of a frame: regions, resampled;
* :mod:`.features`, :mod:`.references`, :mod:`.register`   SIFT registration against a
  stack of reference images on the ideal approach path, best-index search, warm-started
  robust homography refined on intensities (:mod:`.align`, inverse-compositional ECC);
  :mod:`.stackstore` keeps the stacks on disk;
* :mod:`.tracker`    Kalman filter on the landmark pixels, gating jumps;
* :mod:`.pose`       PnP (SQPnP position, IPPE orientation), barometer height;
* :mod:`.baro`       barometer delay and its compensation;
* :mod:`.attitude`   the vision attitude fused with the rate gyros (a Kalman filter per angle);
* :mod:`.estimator`  the pipeline, one frame at a time;
* :mod:`.source`     :class:`VisionStateSource`, the estimator behind the seam;
* :mod:`.diagnostics`  Table 3 and the perception monitor; :mod:`.synthetic` a flight-model-
  free approach for benches and tests.

Nothing here is imported by ``specmon check``; OpenCV is imported inside the functions.
"""
