//! What the cluster scripts in `deploy/` rely on, checked without a cluster: `quadmc plan`, and
//! the Kubernetes manifests parsed, the shard count written once and carried by the kustomization
//! into completions, parallelism and every pod's `--shard`, and the pods' shell scripts run with a
//! stand-in quadmc that records what they would run. (The Slurm scripts run on a real scheduler
//! in `slurm.rs`.)

use std::collections::BTreeMap;
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::process::Command;

use assert_cmd::Command as Bin;
use predicates::prelude::*;
use serde_yaml_ng::Value;

const REPO: &str = env!("CARGO_MANIFEST_DIR");
const QUADMC: &str = env!("CARGO_BIN_EXE_quadmc");

fn smoke() -> String {
    crate::support::bundled("smoke.toml")
}

#[test]
fn plan_prints_the_name_chunks_and_array_of_a_campaign() {
    let out = Bin::new(QUADMC).args(["plan", &smoke()]).output().unwrap();
    assert!(out.status.success());
    assert_eq!(
        String::from_utf8(out.stdout).unwrap(),
        "name=smoke\nsamples=64\nchunk_size=16\nchunks=4\nshards=4\narray=0-3\n"
    );
    Bin::new(QUADMC)
        .args(["plan", &smoke(), "--shards", "3", "--set", "campaign.name=other"])
        .assert()
        .success()
        .stdout(predicate::str::contains("name=other\n").and(predicate::str::contains("shards=3\narray=0-2\n")));
    // more shards than chunks would leave a shard empty; zero is no split
    for n in ["5", "0"] {
        Bin::new(QUADMC)
            .args(["plan", &smoke(), "--shards", n])
            .assert()
            .code(2)
            .stderr(predicate::str::contains(format!("--shards {n}: 1 to 4")));
    }
    Bin::new(QUADMC)
        .args(["plan", "--help"])
        .assert()
        .success()
        .stdout(predicate::str::contains("array=0-3").and(predicate::str::contains("--shards <N>")));
}

/// Every document of a YAML file.
fn documents(path: &Path) -> Vec<Value> {
    let text = std::fs::read_to_string(path).unwrap();
    serde_yaml_ng::Deserializer::from_str(&text)
        .map(|d| serde::Deserialize::deserialize(d).unwrap_or_else(|e| panic!("{}: {e}", path.display())))
        .filter(|v: &Value| !v.is_null())
        .collect()
}

fn get<'a>(v: &'a Value, path: &str) -> &'a Value {
    path.split('.')
        .try_fold(v, |v, key| v.get(key))
        .unwrap_or_else(|| panic!("no {path} in {v:?}"))
}

fn str_of<'a>(v: &'a Value, path: &str) -> &'a str {
    get(v, path)
        .as_str()
        .unwrap_or_else(|| panic!("{path} is not a string"))
}

/// `kind/name` of a resource.
fn key(doc: &Value) -> String {
    format!("{}/{}", str_of(doc, "kind"), str_of(doc, "metadata.name"))
}

/// The resources `kubectl kustomize` would render, by `kind/name`: the files listed, the
/// generated ConfigMap and the replacements applied (only what this kustomization uses: whole
/// values into dotted paths, the target keeping its type as kustomize keeps it).
fn render(dir: &Path) -> BTreeMap<String, Value> {
    let kustomization = &documents(&dir.join("kustomization.yaml"))[0];
    let mut resources = BTreeMap::new();
    for file in get(kustomization, "resources").as_sequence().unwrap() {
        for doc in documents(&dir.join(file.as_str().unwrap())) {
            assert!(resources.insert(key(&doc), doc).is_none(), "a resource twice");
        }
    }
    for generator in get(kustomization, "configMapGenerator").as_sequence().unwrap() {
        let mut data = serde_yaml_ng::Mapping::new();
        for literal in get(generator, "literals").as_sequence().unwrap() {
            let (k, v) = literal.as_str().unwrap().split_once('=').unwrap();
            data.insert(k.into(), v.into());
        }
        let name = str_of(generator, "name");
        let mut cm: Value = serde_yaml_ng::from_str(&format!(
            "{{apiVersion: v1, kind: ConfigMap, metadata: {{name: {name}}}}}"
        ))
        .unwrap();
        cm.as_mapping_mut().unwrap().insert("data".into(), Value::Mapping(data));
        resources.insert(format!("ConfigMap/{name}"), cm);
    }
    for r in get(kustomization, "replacements").as_sequence().unwrap() {
        let source = format!("{}/{}", str_of(r, "source.kind"), str_of(r, "source.name"));
        let value = get(&resources[&source], str_of(r, "source.fieldPath")).clone();
        for target in get(r, "targets").as_sequence().unwrap() {
            let name = format!("{}/{}", str_of(target, "select.kind"), str_of(target, "select.name"));
            let doc = resources.get_mut(&name).unwrap_or_else(|| panic!("no target {name}"));
            for path in get(target, "fieldPaths").as_sequence().unwrap() {
                let mut node = &mut *doc;
                for k in path.as_str().unwrap().split('.') {
                    node = node.get_mut(k).unwrap_or_else(|| panic!("{name} has no {path:?}"));
                }
                let text = value.as_str().unwrap();
                *node = match node {
                    Value::Number(_) => Value::Number(text.parse::<u64>().unwrap().into()),
                    _ => Value::String(text.into()),
                };
            }
        }
    }
    resources
}

/// Runs a container's `sh -c` script with its ConfigMap's environment and `extra`, and a quadmc
/// on PATH that runs `plan` for real and records any other command's arguments.
fn run_pod_script(container: &Value, env: &BTreeMap<String, String>, extra: &[(&str, String)]) -> Vec<String> {
    let command: Vec<&str> = get(container, "command")
        .as_sequence()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert_eq!(command, ["/bin/sh", "-c"]);
    let script = get(container, "args")[0].as_str().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let stub = dir.path().join("quadmc");
    std::fs::write(
        &stub,
        format!(
            "#!/bin/sh\nif [ \"$1\" = plan ]; then exec '{QUADMC}' \"$@\"; fi\nprintf '%s\\n' \"$@\" > '{}'\n",
            dir.path().join("argv").display()
        ),
    )
    .unwrap();
    std::fs::set_permissions(&stub, std::fs::Permissions::from_mode(0o755)).unwrap();
    let path = format!("{}:{}", dir.path().display(), std::env::var("PATH").unwrap_or_default());
    let mut sh = Command::new("/bin/sh");
    sh.arg("-c").arg(script).env("PATH", path);
    for (k, v) in env {
        // the image's /campaigns is the repository's campaigns folder
        sh.env(k, v.replace("/campaigns/", &format!("{REPO}/campaigns/")));
    }
    for (k, v) in extra {
        sh.env(k, v);
    }
    let out = sh.output().unwrap();
    assert!(
        out.status.success(),
        "{script}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let argv = std::fs::read_to_string(dir.path().join("argv")).unwrap();
    argv.lines()
        .map(|l| l.replace(&format!("{REPO}/campaigns/"), "/campaigns/"))
        .collect()
}

#[test]
fn the_kubernetes_manifests_write_the_shard_count_once_and_every_pod_agrees_with_it() {
    let dir = PathBuf::from(REPO).join("deploy/kubernetes");
    let mut files: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .collect();
    files.sort();
    // every file parses, and the kustomization lists every other one
    for f in &files {
        assert!(f.ends_with(".yaml"), "{f}");
        assert!(!documents(&dir.join(f)).is_empty(), "{f}");
    }
    let kustomization = &documents(&dir.join("kustomization.yaml"))[0];
    let mut listed: Vec<&str> = get(kustomization, "resources")
        .as_sequence()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    listed.push("kustomization.yaml");
    listed.sort();
    assert_eq!(listed, files);

    // The shard count is written once: one SHARDS= in all the manifests and no literal --shard.
    let texts: String = files
        .iter()
        .map(|f| std::fs::read_to_string(dir.join(f)).unwrap())
        .collect();
    assert_eq!(texts.matches("SHARDS=").count(), 1, "the shard count is written once");
    for (i, _) in texts.match_indices("--shard ") {
        assert!(
            texts[i..].starts_with("--shard \"$JOB_COMPLETION_INDEX/$SHARDS\""),
            "{}",
            &texts[i..i + 40]
        );
    }
    assert!(texts.contains("Kubernetes 1.29"), "the minimum version is stated");

    let resources = render(&dir);
    let config = &resources["ConfigMap/quadmc-campaign"];
    let env: BTreeMap<String, String> = get(config, "data")
        .as_mapping()
        .unwrap()
        .iter()
        .map(|(k, v)| (k.as_str().unwrap().to_string(), v.as_str().unwrap().to_string()))
        .collect();
    let shards: u64 = env["SHARDS"].parse().unwrap();

    let pvc = &resources["PersistentVolumeClaim/quadmc-reports"];
    assert_eq!(get(pvc, "spec.accessModes")[0].as_str(), Some("ReadWriteMany"));
    let job = &resources["Job/quadmc-shards"];
    let merge = &resources["Job/quadmc-merge"];
    assert_eq!(str_of(job, "spec.completionMode"), "Indexed");
    assert_eq!(get(job, "spec.completions").as_u64(), Some(shards));
    assert_eq!(get(job, "spec.parallelism").as_u64(), Some(shards));
    assert!(get(job, "spec.backoffLimitPerIndex").as_u64().is_some());
    assert_eq!(
        get(merge, "spec.suspend").as_bool(),
        Some(true),
        "the merge waits to be started"
    );
    for j in [job, merge] {
        let pod = get(j, "spec.template.spec");
        // backoffLimitPerIndex requires it, and a failed merge should not loop in place
        assert_eq!(str_of(pod, "restartPolicy"), "Never");
        assert_eq!(
            str_of(&get(pod, "volumes")[0], "persistentVolumeClaim.claimName"),
            "quadmc-reports"
        );
        let container = &get(pod, "containers")[0];
        assert_eq!(
            str_of(&get(container, "envFrom")[0], "configMapRef.name"),
            "quadmc-campaign"
        );
        assert_eq!(str_of(&get(container, "volumeMounts")[0], "mountPath"), "/reports");
    }

    // Each pod runs its shard of the count the Job completes, into the folder the merge reads.
    let container = &get(job, "spec.template.spec.containers")[0];
    let name = "payload_robustness";
    for k in 0..shards {
        let argv = run_pod_script(
            container,
            &env,
            &[("JOB_COMPLETION_INDEX", k.to_string()), ("THREADS", "4".into())],
        );
        let expected = format!(
            "run /campaigns/payload_robustness.toml --shard {k}/{shards} --threads 4 --out /reports/shards/{name}/shard-{k} --resume"
        );
        assert_eq!(argv.join(" "), expected);
    }
    let argv = run_pod_script(&get(merge, "spec.template.spec.containers")[0], &env, &[]);
    let mut expected = vec!["merge".to_string()];
    expected.extend((0..shards).map(|k| format!("/reports/shards/{name}/shard-{k}")));
    expected.extend(["--out".to_string(), format!("/reports/{name}")]);
    assert_eq!(argv, expected);

    // Where kubectl is installed, its own kustomize renders the same resources (offline).
    match Command::new("kubectl")
        .args(["kustomize", dir.to_str().unwrap()])
        .output()
    {
        Ok(out) if out.status.success() => {
            let text = String::from_utf8(out.stdout).unwrap();
            let rendered: BTreeMap<String, Value> = serde_yaml_ng::Deserializer::from_str(&text)
                .map(|d| serde::Deserialize::deserialize(d).unwrap())
                .map(|v: Value| (key(&v), v))
                .collect();
            assert_eq!(rendered, resources, "kubectl kustomize renders something else");
        }
        _ => eprintln!("kubectl not installed: the kustomization is checked by the emulation alone"),
    }
}

/// The Slurm scripts outside Slurm (they run on a real scheduler in `slurm.rs`, where one is
/// installed): they parse, and a task refuses a missing shard count, an index outside 0..N-1 and
/// more shards than chunks before running anything.
#[test]
fn the_slurm_scripts_parse_and_refuse_a_shard_they_cannot_run() {
    let slurm = PathBuf::from(REPO).join("deploy/slurm");
    for script in ["submit.sh", "campaign.sbatch", "merge.sbatch"] {
        let status = Command::new("bash").arg("-n").arg(slurm.join(script)).status().unwrap();
        assert!(status.success(), "{script} does not parse");
    }
    let dir = tempfile::tempdir().unwrap();
    let task = |index: &str, args: &[&str]| {
        Command::new("bash")
            .arg(slurm.join("campaign.sbatch"))
            .args(args)
            .current_dir(dir.path())
            .env("QUADMC", QUADMC)
            .env("SLURM_ARRAY_TASK_ID", index)
            .env("SLURM_CPUS_PER_TASK", "1")
            .output()
            .unwrap()
    };
    let smoke = smoke();
    assert!(!task("0", &[&smoke]).status.success(), "the shard count is required");
    assert_eq!(task("4", &[&smoke, "4"]).status.code(), Some(2), "index 4 of 4");
    let out = task("0", &[&smoke, "5"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--shards 5: 1 to 4"));
    assert!(!dir.path().join("reports").exists(), "nothing ran");
}
