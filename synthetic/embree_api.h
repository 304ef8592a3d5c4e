// The subset of Embree 3's C API the renderer uses (private to renderer.cc).
//
// Why Embree directly and not Open3D's t::geometry::RaycastingScene: Debian's Embree 3.13 is built
// with ray masks enabled (RTC_DEVICE_PROPERTY_RAY_MASK_SUPPORTED = 1) and Open3D 0.16 casts its rays
// with mask 0, so every CastRays / TestOcclusions on Debian 12 reports no hit (point queries work).
// Embree's runtime library comes with Open3D (libembree3-3); its headers need libembree-dev. When the
// headers are installed they are used (and checked against this code); otherwise the declarations
// below, copied from Embree 3.13's rtcore headers (Apache-2.0) for the default configuration
// (RTC_MAX_INSTANCE_LEVEL_COUNT 1, no RTC_MIN_WIDTH, which Debian uses), stand in for them.
#pragma once

#if __has_include(<embree3/rtcore.h>) && !defined(IGEV_EMBREE_OWN_DECLARATIONS)
#include <embree3/rtcore.h>
#else
#include <cstddef>
#include <sys/types.h>

extern "C" {
typedef struct RTCDeviceTy* RTCDevice;
typedef struct RTCSceneTy* RTCScene;
typedef struct RTCGeometryTy* RTCGeometry;

#define RTC_INVALID_GEOMETRY_ID ((unsigned int)-1)

enum RTCDeviceProperty { RTC_DEVICE_PROPERTY_VERSION = 0, RTC_DEVICE_PROPERTY_VERSION_MAJOR = 1 };
enum RTCError { RTC_ERROR_NONE = 0 };
enum RTCGeometryType { RTC_GEOMETRY_TYPE_TRIANGLE = 0 };
enum RTCBufferType { RTC_BUFFER_TYPE_INDEX = 0, RTC_BUFFER_TYPE_VERTEX = 1 };
enum RTCFormat { RTC_FORMAT_UINT3 = 0x5003, RTC_FORMAT_FLOAT3 = 0x9003 };
enum RTCSceneFlags { RTC_SCENE_FLAG_NONE = 0, RTC_SCENE_FLAG_ROBUST = (1 << 2) };
enum RTCBuildQuality { RTC_BUILD_QUALITY_LOW = 0, RTC_BUILD_QUALITY_MEDIUM = 1, RTC_BUILD_QUALITY_HIGH = 2 };
enum RTCIntersectContextFlags { RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT = 0, RTC_INTERSECT_CONTEXT_FLAG_COHERENT = 1 };

typedef void (*RTCFilterFunctionN)(const void* args);

struct RTCIntersectContext {
  enum RTCIntersectContextFlags flags;
  RTCFilterFunctionN filter;
  unsigned int instID[1];
};

inline void rtcInitIntersectContext(struct RTCIntersectContext* context) {
  context->flags = RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT;
  context->filter = nullptr;
  context->instID[0] = RTC_INVALID_GEOMETRY_ID;
}

struct __attribute__((aligned(16))) RTCRay {
  float org_x, org_y, org_z, tnear;
  float dir_x, dir_y, dir_z, time;
  float tfar;
  unsigned int mask, id, flags;
};

struct __attribute__((aligned(16))) RTCHit {
  float Ng_x, Ng_y, Ng_z;
  float u, v;
  unsigned int primID, geomID;
  unsigned int instID[1];
};

struct __attribute__((aligned(16))) RTCRayHit {
  struct RTCRay ray;
  struct RTCHit hit;
};

RTCDevice rtcNewDevice(const char* config);
void rtcReleaseDevice(RTCDevice device);
ssize_t rtcGetDeviceProperty(RTCDevice device, enum RTCDeviceProperty prop);
enum RTCError rtcGetDeviceError(RTCDevice device);
RTCGeometry rtcNewGeometry(RTCDevice device, enum RTCGeometryType type);
void rtcReleaseGeometry(RTCGeometry geometry);
void rtcCommitGeometry(RTCGeometry geometry);
void* rtcSetNewGeometryBuffer(RTCGeometry geometry, enum RTCBufferType type, unsigned int slot, enum RTCFormat format,
                              size_t byteStride, size_t itemCount);
RTCScene rtcNewScene(RTCDevice device);
void rtcReleaseScene(RTCScene scene);
unsigned int rtcAttachGeometry(RTCScene scene, RTCGeometry geometry);
void rtcCommitScene(RTCScene scene);
void rtcSetSceneBuildQuality(RTCScene scene, enum RTCBuildQuality quality);
void rtcSetSceneFlags(RTCScene scene, enum RTCSceneFlags flags);
void rtcIntersect1(RTCScene scene, struct RTCIntersectContext* context, struct RTCRayHit* rayhit);
void rtcOccluded1(RTCScene scene, struct RTCIntersectContext* context, struct RTCRay* ray);
}
#endif
