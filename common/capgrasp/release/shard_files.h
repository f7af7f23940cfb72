// The files of a work-directory build (cluster.h) and the SQL that moves rows between them:
// gathering what a global step reads from every shard, extracting a shard's rows, and the merge
// into the one release, which renumbers the plan's model and instance ids as a single-machine
// build numbers them (ascending, without the gaps rejected sources leave). Finished shard files
// are read with immutable=1 (no locks on a shared filesystem). Functions of the files they name;
// not for two processes on the same local file.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "capgrasp/release/builder.h"

namespace capgrasp::release {

// Seals `local` (journal mode DELETE: one self-contained file) and moves it to `dest` through a
// temporary name beside it, so `dest` appears whole or not at all; across filesystems it is
// copied, then the local file removed.
void PublishShardFile(const std::filesystem::path& local, const std::filesystem::path& dest);
// Removes a database file and its -wal and -shm companions.
void RemoveDatabaseFiles(const std::filesystem::path& file);

// A fresh release file at `local` (any older one replaced) holding what the codebook stage
// reads from every models file: models, stage marks, rejects, views (without their images) and
// view features.
void GatherForCodebook(const std::vector<std::filesystem::path>& models_files,
                       const std::filesystem::path& local,
                       const std::string& parameters_json,
                       const std::string& sources_json);
// `local` = a copy of the shard's models file with the codebook of `codebook_file`.
void CopyWithCodebook(const std::filesystem::path& models_file,
                      const std::filesystem::path& codebook_file,
                      const std::filesystem::path& local);
// A fresh release file at `local` with what neighbours, cross-tests and priors read: every
// shard's models, instances, stage marks, rejects, view directions and bags, the codebook; the
// grasps of `shard`'s models; the meshes of `shard`'s models and of the models they name as
// neighbours (by `neighbours`, the release's options), or with_priors every model's mesh (the
// priors stage verifies scans against every model).
void GatherForPairs(const std::vector<std::filesystem::path>& bags_files,
                    const ShardSpec& shard,
                    const NeighbourOptions& neighbours,
                    bool with_priors,
                    const std::filesystem::path& local,
                    const std::string& parameters_json,
                    const std::string& sources_json);
// `rows` = the neighbours, cross-tests and fit priors of `pairs_local` with their stage marks,
// rejects and timings (a plain SQLite file of those tables).
void ExtractPairRows(const std::filesystem::path& pairs_local, const std::filesystem::path& rows);

// The release at `local` (any older file replaced): every bags file's rows, the codebook and its
// marks, every pairs file's rows, ids renumbered; stage timings summed over the shards. The
// merged file is verified (VerifyRelease) before it is returned; a problem throws
// Error(kDatabase) naming it.
BuildReport MergeShardFiles(const std::vector<std::filesystem::path>& bags_files,
                            const std::filesystem::path& codebook_file,
                            const std::vector<std::filesystem::path>& pairs_files,
                            const std::string& parameters_json,
                            const std::string& sources_json,
                            const std::string& inputs_json,
                            int jobs,
                            const std::filesystem::path& local);

}  // namespace capgrasp::release
