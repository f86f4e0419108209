#pragma once

// The simulator's sensor is any LidarModel now; a default Lidar is the VLP-16 it was.
#include <arcfilter/simulation/lidar.h>
