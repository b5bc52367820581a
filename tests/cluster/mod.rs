//! The cluster: the Slurm one-node cluster and the Kubernetes and Slurm files of deploy/.

mod deploy;
mod slurm;
