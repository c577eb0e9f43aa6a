// Validates deploy/k8s against the Kubernetes OpenAPI schemas (the kubernetes-models package:
// each object's validate() checks types, required fields and formats), applies the GPU
// overlay's patch the way kustomize's strategic merge does for these fields, and checks the
// references between the objects. A deliberately broken copy must fail, so the check can.
//   node tests/validate_k8s.mjs DEPLOY_K8S_DIR
import fs from "node:fs";
import path from "node:path";
import yaml from "js-yaml";

const dir = process.argv[2];
const load = (file) => yaml.loadAll(fs.readFileSync(path.join(dir, file), "utf8")).filter(Boolean);

// apiVersion "apps/v1" and kind "Deployment" -> kubernetes-models/apps/v1/Deployment.
async function validate(object) {
  const module = await import(`kubernetes-models/${object.apiVersion}/${object.kind}`);
  new module[object.kind](object).validate();  // throws, naming the field, on a schema error
}

// Strategic merge for what the overlay patches: maps merge, lists of named objects merge by name.
function merge(base, patch) {
  if (Array.isArray(base) && Array.isArray(patch) && patch.every((p) => p && p.name)) {
    const out = base.map((b) => ({ ...b }));
    for (const p of patch) {
      const i = out.findIndex((b) => b.name === p.name);
      if (i < 0) out.push(p); else out[i] = merge(out[i], p);
    }
    return out;
  }
  if (base && patch && typeof base === "object" && typeof patch === "object" && !Array.isArray(patch)) {
    const out = { ...base };
    for (const [k, v] of Object.entries(patch)) out[k] = k in base ? merge(base[k], v) : v;
    return out;
  }
  return patch;
}

const failures = [];
const check = (ok, message) => { if (!ok) failures.push(message); };
const objects = [];
for (const file of yaml.load(fs.readFileSync(path.join(dir, "kustomization.yaml"), "utf8")).resources)
  for (const object of load(file)) objects.push({ file, object });

for (const { file, object } of objects) {
  try { await validate(object); } catch (e) { failures.push(`${file}: ${object.kind}: ${e.message}`); }
}
const find = (kind, name) => objects.map((o) => o.object).find((o) => o.kind === kind && o.metadata.name === name);

// References between the objects.
const deployment = find("Deployment", "haze");
check(deployment, "no Deployment haze");
const pod = deployment.spec.template;
const container = pod.spec.containers[0];
for (const v of pod.spec.volumes) if (v.persistentVolumeClaim) check(find("PersistentVolumeClaim", v.persistentVolumeClaim.claimName), `volume ${v.name}: no such claim`);
check(find("PersistentVolumeClaim", "haze-store").spec.accessModes.includes("ReadWriteMany"), "the store must be ReadWriteMany");
for (const probe of ["readinessProbe", "livenessProbe"]) check(container[probe]?.httpGet?.path === "/healthz", `${probe} must GET /healthz`);
check(container.resources?.requests?.cpu && container.resources?.requests?.memory, "resource requests are missing");
check(container.env.some((e) => e.name === "HAZE_HOST" && e.value === "0.0.0.0"), "HAZE_HOST must be 0.0.0.0");
const service = find("Service", "haze");
for (const [k, v] of Object.entries(service.spec.selector)) check(pod.metadata.labels[k] === v, `Service selector ${k} does not match the pods`);
const ports = container.ports.map((p) => p.name);
check(service.spec.ports.every((p) => ports.includes(p.targetPort)), "Service targetPort names no container port");
const hpa = find("HorizontalPodAutoscaler", "haze");
check(hpa && find(hpa.spec.scaleTargetRef.kind, hpa.spec.scaleTargetRef.name), "the autoscaler targets nothing");
const ingresses = objects.map((o) => o.object).filter((o) => o.kind === "Ingress");
check(ingresses.some((i) => i.metadata.annotations?.["nginx.ingress.kubernetes.io/upstream-hash-by"]), "no ingress hashes by volume");
for (const i of ingresses)
  for (const rule of i.spec.rules) for (const p of rule.http.paths) check(p.backend.service.name === service.metadata.name, `ingress ${i.metadata.name}: unknown service`);

// The GPU overlay: the patched Deployment must still be valid and ask for one GPU.
const overlay = yaml.load(fs.readFileSync(path.join(dir, "gpu/kustomization.yaml"), "utf8"));
check(overlay.resources.includes(".."), "the GPU overlay must build on the base");
for (const { path: patchFile } of overlay.patches) {
  const patch = load(path.join("gpu", patchFile))[0];
  const patched = merge(deployment, patch);
  try { await validate(patched); } catch (e) { failures.push(`gpu/${patchFile}: ${e.message}`); }
  const gpuContainer = patched.spec.template.spec.containers[0];
  check(gpuContainer.resources.limits["nvidia.com/gpu"] === 1, "the GPU overlay must limit nvidia.com/gpu to 1");
  check(gpuContainer.env.some((e) => e.name === "NVIDIA_DRIVER_CAPABILITIES" && e.value.includes("graphics")), "NVIDIA_DRIVER_CAPABILITIES must include graphics");
  check(gpuContainer.env.some((e) => e.name === "HAZE_HOST"), "the overlay lost the base's environment");
}

// The validator itself can fail.
const broken = structuredClone(deployment);
broken.spec.replicas = "three";
let rejected = false;
try { await validate(broken); } catch { rejected = true; }
check(rejected, "a Deployment with replicas: \"three\" passed validation");

if (failures.length) {
  for (const f of failures) console.log("FAIL: " + f);
  process.exit(1);
}
console.log(`k8s: ${objects.length} objects and the GPU overlay valid against the schemas; 1 passed, 0 failed`);
